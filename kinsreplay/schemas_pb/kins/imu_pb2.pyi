from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Optional as _Optional

DESCRIPTOR: _descriptor.FileDescriptor

class Imu(_message.Message):
    __slots__ = ("time_s", "dt_s", "gyro_x", "gyro_y", "gyro_z", "acc_x", "acc_y", "acc_z", "gyro_freq_x", "gyro_freq_y", "gyro_freq_z", "temp_k")
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    DT_S_FIELD_NUMBER: _ClassVar[int]
    GYRO_X_FIELD_NUMBER: _ClassVar[int]
    GYRO_Y_FIELD_NUMBER: _ClassVar[int]
    GYRO_Z_FIELD_NUMBER: _ClassVar[int]
    ACC_X_FIELD_NUMBER: _ClassVar[int]
    ACC_Y_FIELD_NUMBER: _ClassVar[int]
    ACC_Z_FIELD_NUMBER: _ClassVar[int]
    GYRO_FREQ_X_FIELD_NUMBER: _ClassVar[int]
    GYRO_FREQ_Y_FIELD_NUMBER: _ClassVar[int]
    GYRO_FREQ_Z_FIELD_NUMBER: _ClassVar[int]
    TEMP_K_FIELD_NUMBER: _ClassVar[int]
    time_s: float
    dt_s: float
    gyro_x: float
    gyro_y: float
    gyro_z: float
    acc_x: float
    acc_y: float
    acc_z: float
    gyro_freq_x: float
    gyro_freq_y: float
    gyro_freq_z: float
    temp_k: float
    def __init__(self, time_s: _Optional[float] = ..., dt_s: _Optional[float] = ..., gyro_x: _Optional[float] = ..., gyro_y: _Optional[float] = ..., gyro_z: _Optional[float] = ..., acc_x: _Optional[float] = ..., acc_y: _Optional[float] = ..., acc_z: _Optional[float] = ..., gyro_freq_x: _Optional[float] = ..., gyro_freq_y: _Optional[float] = ..., gyro_freq_z: _Optional[float] = ..., temp_k: _Optional[float] = ...) -> None: ...
