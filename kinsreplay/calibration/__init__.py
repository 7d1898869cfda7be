"""Fitting calibration tables from calibration recordings (gyro rate-table sessions)."""
