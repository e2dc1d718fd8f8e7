"""Baseline of Bojarski et al. 2016 (PilotNet), adapted to 1-D perception vectors."""
