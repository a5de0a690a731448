"""Plants the loop can fly: the rigid-body (nominal) plant of the proofs."""
