from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Optional as _Optional

DESCRIPTOR: _descriptor.FileDescriptor

class GnssFix(_message.Message):
    __slots__ = ("time_s", "lat_rad", "lon_rad", "alt_m", "vn_mps", "ve_mps", "vd_mps", "pos_std_n_m", "pos_std_e_m", "pos_std_d_m", "vel_std_mps", "hdop", "fix_type", "num_sats")
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    LAT_RAD_FIELD_NUMBER: _ClassVar[int]
    LON_RAD_FIELD_NUMBER: _ClassVar[int]
    ALT_M_FIELD_NUMBER: _ClassVar[int]
    VN_MPS_FIELD_NUMBER: _ClassVar[int]
    VE_MPS_FIELD_NUMBER: _ClassVar[int]
    VD_MPS_FIELD_NUMBER: _ClassVar[int]
    POS_STD_N_M_FIELD_NUMBER: _ClassVar[int]
    POS_STD_E_M_FIELD_NUMBER: _ClassVar[int]
    POS_STD_D_M_FIELD_NUMBER: _ClassVar[int]
    VEL_STD_MPS_FIELD_NUMBER: _ClassVar[int]
    HDOP_FIELD_NUMBER: _ClassVar[int]
    FIX_TYPE_FIELD_NUMBER: _ClassVar[int]
    NUM_SATS_FIELD_NUMBER: _ClassVar[int]
    time_s: float
    lat_rad: float
    lon_rad: float
    alt_m: float
    vn_mps: float
    ve_mps: float
    vd_mps: float
    pos_std_n_m: float
    pos_std_e_m: float
    pos_std_d_m: float
    vel_std_mps: float
    hdop: float
    fix_type: int
    num_sats: int
    def __init__(self, time_s: _Optional[float] = ..., lat_rad: _Optional[float] = ..., lon_rad: _Optional[float] = ..., alt_m: _Optional[float] = ..., vn_mps: _Optional[float] = ..., ve_mps: _Optional[float] = ..., vd_mps: _Optional[float] = ..., pos_std_n_m: _Optional[float] = ..., pos_std_e_m: _Optional[float] = ..., pos_std_d_m: _Optional[float] = ..., vel_std_mps: _Optional[float] = ..., hdop: _Optional[float] = ..., fix_type: _Optional[int] = ..., num_sats: _Optional[int] = ...) -> None: ...
