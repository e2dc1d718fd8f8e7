"""Studies that run the pipeline several times with one value varied (``bcnav study``)."""
