"""Results on disk: the run folder (one atomic write), metrics and plots."""
