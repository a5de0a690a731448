"""One run end to end: config, build, fly, write the run folder; one signal behaviour."""
