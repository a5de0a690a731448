"""Reference trajectories: the vehicle's (position, yaw, derivatives) and the arm's (joints)."""
