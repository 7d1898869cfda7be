from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Optional as _Optional

DESCRIPTOR: _descriptor.FileDescriptor

class Magnetometer(_message.Message):
    __slots__ = ("time_s", "mag_x_t", "mag_y_t", "mag_z_t")
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    MAG_X_T_FIELD_NUMBER: _ClassVar[int]
    MAG_Y_T_FIELD_NUMBER: _ClassVar[int]
    MAG_Z_T_FIELD_NUMBER: _ClassVar[int]
    time_s: float
    mag_x_t: float
    mag_y_t: float
    mag_z_t: float
    def __init__(self, time_s: _Optional[float] = ..., mag_x_t: _Optional[float] = ..., mag_y_t: _Optional[float] = ..., mag_z_t: _Optional[float] = ...) -> None: ...
