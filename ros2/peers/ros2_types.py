"""ROS 2's message types as Cyclone DDS sees them under rmw_cyclonedds:
the ROS 2 type names (<pkg>::msg::dds_::<Name>_) and @final structs,
encoded as XCDR1. Shared by the peers of ros2/tests (echo.py, robot.py)."""

from dataclasses import dataclass

import cyclonedds.idl.annotations as annotate
from cyclonedds.idl import IdlStruct, types


@dataclass
@annotate.final
class Time_(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: types.int32
    nanosec: types.uint32


@dataclass
@annotate.final
class Header_(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time_
    frame_id: str


@dataclass
@annotate.final
class JointState_(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header_
    name: types.sequence[str]
    position: types.sequence[types.float64]
    velocity: types.sequence[types.float64]
    effort: types.sequence[types.float64]


# The same type name, cut short after the header: a truncated JointState.
@dataclass
@annotate.final
class TruncatedJointState_(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header_


# The same type name, its names a count of one and then a string length
# far past the end of the message: a malformed JointState.
@dataclass
@annotate.final
class MalformedJointState_(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header_
    name: types.sequence[types.uint32]


@dataclass
@annotate.final
class Vector3_(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: types.float64
    y: types.float64
    z: types.float64


@dataclass
@annotate.final
class Wrench_(IdlStruct, typename="geometry_msgs::msg::dds_::Wrench_"):
    force: Vector3_
    torque: Vector3_


@dataclass
@annotate.final
class WrenchStamped_(IdlStruct, typename="geometry_msgs::msg::dds_::WrenchStamped_"):
    header: Header_
    wrench: Wrench_


@dataclass
@annotate.final
class MultiArrayDimension_(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str
    size: types.uint32
    stride: types.uint32


@dataclass
@annotate.final
class MultiArrayLayout_(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: types.sequence[MultiArrayDimension_]
    data_offset: types.uint32


@dataclass
@annotate.final
class Float64MultiArray_(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    layout: MultiArrayLayout_
    data: types.sequence[types.float64]


@dataclass
@annotate.final
class String_(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str


@dataclass
@annotate.final
class Point_(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: types.float64
    y: types.float64
    z: types.float64


@dataclass
@annotate.final
class Quaternion_(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: types.float64
    y: types.float64
    z: types.float64
    w: types.float64


@dataclass
@annotate.final
class Pose_(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point_
    orientation: Quaternion_


# ros/delayref_msgs/msg/DrcState.msg
@dataclass
@annotate.final
class DrcState_(IdlStruct, typename="delayref_msgs::msg::dds_::DrcState_"):
    header: Header_
    time: types.float64
    path_variable: types.float64
    delay: types.float64
    path_rate: types.float64
    delay_rate: types.float64
    ik_residual: types.float64
    contacts: types.sequence[str]
    normal_force: types.sequence[types.float64]
    depth: types.sequence[types.float64]
    reference_pose: Pose_
    contact_delay_rate: types.sequence[types.float64]
    held: bool
    hold_reason: str


# std_srvs/srv/Trigger as rmw_cyclonedds puts it on the wire: each request
# and reply starts with the client's id (the last 8 bytes of its GUID) and
# the request's sequence number (high, low); an empty request has ROS 2's
# one placeholder byte.
@dataclass
@annotate.final
class Trigger_Request_(IdlStruct, typename="std_srvs::srv::dds_::Trigger_Request_"):
    client: types.array[types.uint8, 8]
    sequence_high: types.int32
    sequence_low: types.uint32
    structure_needs_at_least_one_member: types.uint8


@dataclass
@annotate.final
class Trigger_Response_(IdlStruct, typename="std_srvs::srv::dds_::Trigger_Response_"):
    client: types.array[types.uint8, 8]
    sequence_high: types.int32
    sequence_low: types.uint32
    success: bool
    message: str
