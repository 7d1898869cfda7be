from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Optional as _Optional

DESCRIPTOR: _descriptor.FileDescriptor

class Reference(_message.Message):
    __slots__ = ("time_s", "lat_rad", "lon_rad", "alt_m", "vn_mps", "ve_mps", "vd_mps", "roll_rad", "pitch_rad", "heading_rad")
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    LAT_RAD_FIELD_NUMBER: _ClassVar[int]
    LON_RAD_FIELD_NUMBER: _ClassVar[int]
    ALT_M_FIELD_NUMBER: _ClassVar[int]
    VN_MPS_FIELD_NUMBER: _ClassVar[int]
    VE_MPS_FIELD_NUMBER: _ClassVar[int]
    VD_MPS_FIELD_NUMBER: _ClassVar[int]
    ROLL_RAD_FIELD_NUMBER: _ClassVar[int]
    PITCH_RAD_FIELD_NUMBER: _ClassVar[int]
    HEADING_RAD_FIELD_NUMBER: _ClassVar[int]
    time_s: float
    lat_rad: float
    lon_rad: float
    alt_m: float
    vn_mps: float
    ve_mps: float
    vd_mps: float
    roll_rad: float
    pitch_rad: float
    heading_rad: float
    def __init__(self, time_s: _Optional[float] = ..., lat_rad: _Optional[float] = ..., lon_rad: _Optional[float] = ..., alt_m: _Optional[float] = ..., vn_mps: _Optional[float] = ..., ve_mps: _Optional[float] = ..., vd_mps: _Optional[float] = ..., roll_rad: _Optional[float] = ..., pitch_rad: _Optional[float] = ..., heading_rad: _Optional[float] = ...) -> None: ...
