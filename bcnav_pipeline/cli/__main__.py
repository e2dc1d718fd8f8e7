from bcnav_pipeline.cli import run

run()
