"""IBVS sensing and its loop (thesis chapter 3): camera, line targets, features, sensors."""
