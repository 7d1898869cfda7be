from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Optional as _Optional

DESCRIPTOR: _descriptor.FileDescriptor

class NavSolution(_message.Message):
    __slots__ = ("time_s", "lat_rad", "lon_rad", "alt_m", "vn_mps", "ve_mps", "vd_mps", "roll_rad", "pitch_rad", "heading_rad", "pos_std_n_m", "pos_std_e_m", "pos_std_d_m", "vel_std_n_mps", "vel_std_e_mps", "vel_std_d_mps", "roll_std_rad", "pitch_std_rad", "heading_std_rad", "mode", "gnss_used", "in_outage")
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
    POS_STD_N_M_FIELD_NUMBER: _ClassVar[int]
    POS_STD_E_M_FIELD_NUMBER: _ClassVar[int]
    POS_STD_D_M_FIELD_NUMBER: _ClassVar[int]
    VEL_STD_N_MPS_FIELD_NUMBER: _ClassVar[int]
    VEL_STD_E_MPS_FIELD_NUMBER: _ClassVar[int]
    VEL_STD_D_MPS_FIELD_NUMBER: _ClassVar[int]
    ROLL_STD_RAD_FIELD_NUMBER: _ClassVar[int]
    PITCH_STD_RAD_FIELD_NUMBER: _ClassVar[int]
    HEADING_STD_RAD_FIELD_NUMBER: _ClassVar[int]
    MODE_FIELD_NUMBER: _ClassVar[int]
    GNSS_USED_FIELD_NUMBER: _ClassVar[int]
    IN_OUTAGE_FIELD_NUMBER: _ClassVar[int]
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
    pos_std_n_m: float
    pos_std_e_m: float
    pos_std_d_m: float
    vel_std_n_mps: float
    vel_std_e_mps: float
    vel_std_d_mps: float
    roll_std_rad: float
    pitch_std_rad: float
    heading_std_rad: float
    mode: int
    gnss_used: int
    in_outage: int
    def __init__(self, time_s: _Optional[float] = ..., lat_rad: _Optional[float] = ..., lon_rad: _Optional[float] = ..., alt_m: _Optional[float] = ..., vn_mps: _Optional[float] = ..., ve_mps: _Optional[float] = ..., vd_mps: _Optional[float] = ..., roll_rad: _Optional[float] = ..., pitch_rad: _Optional[float] = ..., heading_rad: _Optional[float] = ..., pos_std_n_m: _Optional[float] = ..., pos_std_e_m: _Optional[float] = ..., pos_std_d_m: _Optional[float] = ..., vel_std_n_mps: _Optional[float] = ..., vel_std_e_mps: _Optional[float] = ..., vel_std_d_mps: _Optional[float] = ..., roll_std_rad: _Optional[float] = ..., pitch_std_rad: _Optional[float] = ..., heading_std_rad: _Optional[float] = ..., mode: _Optional[int] = ..., gnss_used: _Optional[int] = ..., in_outage: _Optional[int] = ...) -> None: ...
