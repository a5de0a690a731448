"""The downward camera of Ch. 3: line targets, image features, sensors, the IBVS loop."""
