"""Studies built on the simulator: the paper reproduction and parameter sweeps."""
