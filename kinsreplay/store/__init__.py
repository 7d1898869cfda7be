"""MCAP store: chunked, zstd-compressed MCAP files of protobuf channels, read and written as
numpy records (see :mod:`kinsreplay.store.writer`, :mod:`kinsreplay.store.reader`)."""

from kinsreplay.store.reader import ChannelInfo, McapReader
from kinsreplay.store.writer import McapWriter

__all__ = ["ChannelInfo", "McapReader", "McapWriter"]
