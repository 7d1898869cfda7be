"""Simulation: trajectories and sensor error models for samples, tests and benchmarks.

Entry point: :func:`kinsreplay.sim.recording.simulate` (scenario, config, seed, duration,
perfect) -> :class:`~kinsreplay.sim.recording.Recording` (channels, metadata, truth
trajectory); :func:`~kinsreplay.sim.recording.write_mcap` and
:func:`~kinsreplay.sim.raw_files.write_raw_files` store it.  Modules:

* ``trajectory`` -- spline truth with exact derivatives (:class:`Trajectory`, ``states(t)``);
* ``drive``, ``flight``, ``static`` -- the scenarios;
* ``imu`` (gyros through ``gyro_model``, accelerometers, warm-up), ``magnetometer``,
  ``pressure``, ``gnss``, ``reference`` -- the sensors; ``noise`` -- Gauss-Markov, lag,
  quantization;
* ``nmea``, ``raw_files`` -- the importers' raw formats;
* ``gyro_model``, ``gyro_calibration`` -- the wave-gyro error model and the rate-table
  calibration session (engineer C).
"""
