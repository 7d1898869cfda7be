from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Optional as _Optional

DESCRIPTOR: _descriptor.FileDescriptor

class Innovation(_message.Message):
    __slots__ = ("time_s", "source", "dim", "nis", "rejected", "r0", "r1", "r2")
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    SOURCE_FIELD_NUMBER: _ClassVar[int]
    DIM_FIELD_NUMBER: _ClassVar[int]
    NIS_FIELD_NUMBER: _ClassVar[int]
    REJECTED_FIELD_NUMBER: _ClassVar[int]
    R0_FIELD_NUMBER: _ClassVar[int]
    R1_FIELD_NUMBER: _ClassVar[int]
    R2_FIELD_NUMBER: _ClassVar[int]
    time_s: float
    source: int
    dim: int
    nis: float
    rejected: int
    r0: float
    r1: float
    r2: float
    def __init__(self, time_s: _Optional[float] = ..., source: _Optional[int] = ..., dim: _Optional[int] = ..., nis: _Optional[float] = ..., rejected: _Optional[int] = ..., r0: _Optional[float] = ..., r1: _Optional[float] = ..., r2: _Optional[float] = ...) -> None: ...
