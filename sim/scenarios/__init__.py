"""Named scenarios and how one becomes a ready-to-fly setup: registry, config, build."""
