"""Everything that runs in time, in subpackages that show its layers (see sim/README.md)."""
