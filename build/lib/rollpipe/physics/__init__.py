"""Pure functions on arrays: kinematics, differentiation, harmonic fits, rig physics."""
