"""Many runs: controller comparison, sweeps and their report, the closed-loop benchmark."""
