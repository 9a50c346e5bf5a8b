"""Arm namespaces of the dVRK (shared by the client and the sim node)."""

NAMESPACES = {"psm1": "/PSM1", "psm2": "/PSM2"}
