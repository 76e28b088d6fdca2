"""Run figures from a recorded bag alone: path tracking, wheel-speed tracking, sensor and motor energy.

Modules: :mod:`.run` (one run: verify, decode, figures), :mod:`.cdr` (decoding), :mod:`.geometry`,
:mod:`.report` (several runs side by side), :mod:`.plots`.

Inputs (topics of docs/architecture.md; times are header stamps, so wall-clock or sim-time recording
give the same figures):

* ``/odom`` nav_msgs/Odometry, ground truth every fast period T: ``header.stamp``, ``pose.pose.position.x/y``,
  ``pose.pose.orientation`` (yaw).
* ``/path`` nav_msgs/Path: the polyline ``poses[i].pose.position.x/y`` (the last message is used).
* ``/joint_states`` sensor_msgs/JointState: true wheel speed ``velocity`` (rad/s), applied voltage
  ``effort`` (V); ``/wheel_currents``: motor current ``effort`` (A); ``/wheel_speed_ref``: references
  ``velocity`` (rad/s), stamped t_k, held between samples. Wheels are matched by name: a joint name
  containing ``left`` / ``right``; messages without names are taken in the order (left, right).
* ``/sensor/schedule`` sensor_msgs/TimeReference: ``source == 'sample'`` counts a position sample.
* ``/sensor/energy`` dr_ugv_msgs/SensorEnergy, stamped t_k, cumulative: ``samples`` and ``energy`` (J).
* ``/pursuit/tracking`` dr_ugv_msgs/PursuitTracking, stamped with the sample's t_k: ``goal_reached``.
* ``/wheel_odometry/odom`` nav_msgs/Odometry (optional): the wheel odometry, for its drift from ``/odom`` (the
  distance between the two at the stamps both have: at the end of the run and at most).
* ``/<wheel>/voltage_cmd`` dr_ugv_msgs/WheelCommand (optional): command u(k) in ``voltage`` (V), for the
  dead-zone and saturation times.

Custom data of the bag (filled by the recorder): ``strategy`` (``fast``, ``IC``, ``MBDR``...), ``N``
(integer, slow/fast period ratio), ``scenario`` (name), and optionally ``dead_zone_V`` and ``saturation_V``
(actuator, V, as in dr_ugv_control.actuator: dead zone when |u| <= dead_zone, saturation when
|u| > saturation) and ``sensor_energy_per_sample_J`` (used only when ``/sensor/energy`` is absent).

Definitions:

* The run goes from the first ``/odom`` stamp to the first ``goal_reached`` true (completion time) or to
  the last ``/odom`` stamp. Every figure uses that window.
* Cross-track error: unsigned distance from each ground-truth position to the nearest point of the path
  polyline (projection on every segment, clipped to its ends); RMS, mean, 95th percentile (linear
  interpolation) and max, m. Heading error: yaw minus the heading of that nearest segment, wrapped to
  (-pi, pi]; RMS and max of its magnitude, rad.
* Wheel-speed error: held reference minus true speed at each ``/joint_states`` stamp from the first
  reference on; RMS and max |.| per wheel, rad/s.
* Motor electrical energy per wheel: the simulator publishes at t_k the voltage held over [t_{k-1}, t_k)
  (``/joint_states`` effort) and the mean armature current over that period (``/wheel_currents``), so
  E = sum_k V_k i_k (t_k - t_{k-1}) over the stamps common to both is exact (no quadrature error), J.
  It is the net energy: regenerated power counts negative.
* Sensor energy: the last ``energy`` at or before the end of the window, J; samples: ``sample`` periods
  of ``/sensor/schedule`` in the window (or the last ``samples`` value without a schedule). Total = sensor
  + motor. Only :data:`ENERGY_SERIES_POINTS` evenly spaced ``/sensor/energy`` messages (always including
  that last one) are decoded: enough for the cumulative-energy plot, and the cost does not grow with the run.
* Dead-zone / saturation time per wheel: number of commands in the window in that state times the median
  command period, s (NaN without the actuator custom data or the command topic).

Decoding avoids per-message Python work for the fixed-layout topics: messages of one topic that share
their length and every length, count and string byte of a first message (the template) have their numbers
at the same offsets, which are then read for all of them at once with numpy; other messages are decoded
one by one by the same CDR walker.
"""
from __future__ import annotations

from dr_ugv_analysis.cdr import decode_topic
from dr_ugv_analysis.geometry import cross_track, motor_energy
from dr_ugv_analysis.report import compare, format_summary, format_table, report_json, write_csv
from dr_ugv_analysis.run import (
    JOINT_STATES,
    ODOM,
    PATH,
    SCHEDULE,
    SENSOR_ENERGY,
    TRACKING,
    TYPES,
    WHEEL_CURRENTS,
    WHEEL_SPEED_REF,
    Run,
    RunReport,
    RunSeries,
    analyze,
    analyze_bags,
)

__all__ = [
    'RunReport', 'RunSeries', 'Run', 'analyze', 'analyze_bags', 'cross_track', 'motor_energy',
    'compare', 'format_table', 'format_summary', 'write_csv', 'report_json', 'decode_topic',
    'ODOM', 'PATH', 'JOINT_STATES', 'WHEEL_CURRENTS', 'WHEEL_SPEED_REF', 'SCHEDULE', 'SENSOR_ENERGY',
    'TRACKING', 'TYPES',
]
