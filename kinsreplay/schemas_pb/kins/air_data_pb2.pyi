from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Optional as _Optional

DESCRIPTOR: _descriptor.FileDescriptor

class AirData(_message.Message):
    __slots__ = ("time_s", "p_static_pa", "p_total_pa", "t_air_k")
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    P_STATIC_PA_FIELD_NUMBER: _ClassVar[int]
    P_TOTAL_PA_FIELD_NUMBER: _ClassVar[int]
    T_AIR_K_FIELD_NUMBER: _ClassVar[int]
    time_s: float
    p_static_pa: float
    p_total_pa: float
    t_air_k: float
    def __init__(self, time_s: _Optional[float] = ..., p_static_pa: _Optional[float] = ..., p_total_pa: _Optional[float] = ..., t_air_k: _Optional[float] = ...) -> None: ...
