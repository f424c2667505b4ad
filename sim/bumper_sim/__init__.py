"""bumper's ground-truth world: MuJoCo scenarios of the seed's experiments (see sim/README.md)."""
