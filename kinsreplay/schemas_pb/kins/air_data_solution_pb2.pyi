from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Optional as _Optional

DESCRIPTOR: _descriptor.FileDescriptor

class AirDataSolution(_message.Message):
    __slots__ = ("time_s", "ias_mps", "tas_mps", "mach", "h_abs_m", "h_rel_m", "vz_mps", "flags")
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    IAS_MPS_FIELD_NUMBER: _ClassVar[int]
    TAS_MPS_FIELD_NUMBER: _ClassVar[int]
    MACH_FIELD_NUMBER: _ClassVar[int]
    H_ABS_M_FIELD_NUMBER: _ClassVar[int]
    H_REL_M_FIELD_NUMBER: _ClassVar[int]
    VZ_MPS_FIELD_NUMBER: _ClassVar[int]
    FLAGS_FIELD_NUMBER: _ClassVar[int]
    time_s: float
    ias_mps: float
    tas_mps: float
    mach: float
    h_abs_m: float
    h_rel_m: float
    vz_mps: float
    flags: int
    def __init__(self, time_s: _Optional[float] = ..., ias_mps: _Optional[float] = ..., tas_mps: _Optional[float] = ..., mach: _Optional[float] = ..., h_abs_m: _Optional[float] = ..., h_rel_m: _Optional[float] = ..., vz_mps: _Optional[float] = ..., flags: _Optional[int] = ...) -> None: ...
