"""Importers: raw telemetry, NMEA, PX4 ULog, i2Nav/KF-GINS text and ROS 2 bags into MCAP channels.

One module per source format turns a stream of text or bytes into numpy structured records of
``kinsreplay.channels.channel_dtype(topic)``, counting what it read, imported and rejected in a
:class:`kinsreplay.importers.report.SourceReport`.  :mod:`kinsreplay.importers.sink` writes them
to a new recording or into an existing one.
"""
