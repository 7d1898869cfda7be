"""The KINS algorithms: pure numerics, no I/O.  Frames NED (navigation) and FRD (body); SI units."""
