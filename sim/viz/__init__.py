"""meshcat views of a run: one scene builder, the self-contained replay.html, the live view."""
