"""A plan's motion as a contact schedule of phases (single, dual, quintic blend), the CoM and the
feet at any time, and the swing paths."""
