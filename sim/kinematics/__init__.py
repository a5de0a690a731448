"""Arm geometry: IK, joint-limit poses, clearance, home and hanging poses, authority, gains."""
