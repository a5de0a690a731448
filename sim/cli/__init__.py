"""The uam command line, a thin parser over the library (entry point sim.cli.uam:main)."""
