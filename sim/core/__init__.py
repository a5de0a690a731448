"""The loop and what it steps: integrators, actuators, disturbances, payload, recorder, status."""
