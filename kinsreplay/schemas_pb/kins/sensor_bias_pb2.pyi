from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Optional as _Optional

DESCRIPTOR: _descriptor.FileDescriptor

class SensorBias(_message.Message):
    __slots__ = ("time_s", "gyro_bias_x", "gyro_bias_y", "gyro_bias_z", "acc_bias_x", "acc_bias_y", "acc_bias_z", "gyro_bias_std_x", "gyro_bias_std_y", "gyro_bias_std_z", "acc_bias_std_x", "acc_bias_std_y", "acc_bias_std_z")
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    GYRO_BIAS_X_FIELD_NUMBER: _ClassVar[int]
    GYRO_BIAS_Y_FIELD_NUMBER: _ClassVar[int]
    GYRO_BIAS_Z_FIELD_NUMBER: _ClassVar[int]
    ACC_BIAS_X_FIELD_NUMBER: _ClassVar[int]
    ACC_BIAS_Y_FIELD_NUMBER: _ClassVar[int]
    ACC_BIAS_Z_FIELD_NUMBER: _ClassVar[int]
    GYRO_BIAS_STD_X_FIELD_NUMBER: _ClassVar[int]
    GYRO_BIAS_STD_Y_FIELD_NUMBER: _ClassVar[int]
    GYRO_BIAS_STD_Z_FIELD_NUMBER: _ClassVar[int]
    ACC_BIAS_STD_X_FIELD_NUMBER: _ClassVar[int]
    ACC_BIAS_STD_Y_FIELD_NUMBER: _ClassVar[int]
    ACC_BIAS_STD_Z_FIELD_NUMBER: _ClassVar[int]
    time_s: float
    gyro_bias_x: float
    gyro_bias_y: float
    gyro_bias_z: float
    acc_bias_x: float
    acc_bias_y: float
    acc_bias_z: float
    gyro_bias_std_x: float
    gyro_bias_std_y: float
    gyro_bias_std_z: float
    acc_bias_std_x: float
    acc_bias_std_y: float
    acc_bias_std_z: float
    def __init__(self, time_s: _Optional[float] = ..., gyro_bias_x: _Optional[float] = ..., gyro_bias_y: _Optional[float] = ..., gyro_bias_z: _Optional[float] = ..., acc_bias_x: _Optional[float] = ..., acc_bias_y: _Optional[float] = ..., acc_bias_z: _Optional[float] = ..., gyro_bias_std_x: _Optional[float] = ..., gyro_bias_std_y: _Optional[float] = ..., gyro_bias_std_z: _Optional[float] = ..., acc_bias_std_x: _Optional[float] = ..., acc_bias_std_y: _Optional[float] = ..., acc_bias_std_z: _Optional[float] = ...) -> None: ...
