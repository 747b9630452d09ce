#!/usr/bin/env python3
"""Write a strapnav dataset directory as a ROS 2 bag (rosbag2, MCAP storage, CDR), with the
independent `rosbags` library, as a ROS 2 driver stack would have recorded it.

    python3 tests/clients/write_ros2_bag.py DATASET BAG [--start-ns NS]

ROS conventions (REP 103/145): the IMU's and magnetometer's vectors in the body's
Forward-Left-Up frame (our FRD with y and z negated), flux in tesla, NavSatFix altitude above
the WGS-84 ellipsoid with an ENU covariance, FluidPressure in pascal. Topics: /imu/data (Imu),
/fix (NavSatFix), /imu/mag (MagneticField), /pressure (FluidPressure), and /imu/raw, a second
Imu topic (zeros) so the importer must be told which IMU to read. Stamps are START + t (START: noon UTC of the dataset's date).
"""

import argparse
import csv
import datetime
import tomllib
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore


def rows(path):
    with open(path, newline="") as f:
        return [r for r in csv.DictReader(f)]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dataset")
    ap.add_argument("bag")
    ap.add_argument("--start-ns", type=int, help="stamp of t = 0 (default: noon UTC of the dataset's date)")
    a = ap.parse_args()
    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    d = Path(a.dataset)
    if a.start_ns is None:
        date = tomllib.loads((d / "dataset.toml").read_text())["dataset"].get("date", "2026-01-01")
        noon = datetime.datetime.fromisoformat(f"{date}T12:00:00+00:00")
        a.start_ns = int(noon.timestamp()) * 10**9

    def header(t_s, frame):
        ns = a.start_ns + round(float(t_s) * 1e9)
        return T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame)

    def vec(x, y, z):
        return T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)

    zeros9 = np.zeros(9, dtype=np.float64)
    messages = []  # (stamp ns, topic, message)
    for r in rows(d / "imu.csv"):
        g = [float(r[k]) for k in ("gx", "gy", "gz")]
        f = [float(r[k]) for k in ("ax", "ay", "az")]
        m = T["sensor_msgs/msg/Imu"](
            header=header(r["t"], "imu_link"),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=np.array([-1.0] + [0.0] * 8),
            angular_velocity=vec(g[0], -g[1], -g[2]),
            angular_velocity_covariance=zeros9,
            linear_acceleration=vec(f[0], -f[1], -f[2]),
            linear_acceleration_covariance=zeros9,
        )
        messages.append((r["t"], "/imu/data", m))
        raw = T["sensor_msgs/msg/Imu"](
            header=header(r["t"], "imu_raw"),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=zeros9,
            angular_velocity=vec(0.0, 0.0, 0.0),
            angular_velocity_covariance=zeros9,
            linear_acceleration=vec(0.0, 0.0, 0.0),
            linear_acceleration_covariance=zeros9,
        )
        messages.append((r["t"], "/imu/raw", raw))
    for r in rows(d / "gps.csv"):
        fixed = r["fix"] == "1"
        h, v = (float(r["hacc"]) if r["hacc"] else 0.0), (float(r["vacc"]) if r["vacc"] else 0.0)
        m = T["sensor_msgs/msg/NavSatFix"](
            header=header(r["t"], "gps_antenna"),
            status=T["sensor_msgs/msg/NavSatStatus"](status=0 if fixed else -1, service=1),
            latitude=float(r["lat"]) if fixed else float("nan"),
            longitude=float(r["lon"]) if fixed else float("nan"),
            altitude=float(r["h"]) if fixed else float("nan"),
            position_covariance=np.array([h * h, 0, 0, 0, h * h, 0, 0, 0, v * v], dtype=np.float64),
            position_covariance_type=2,
        )
        messages.append((r["t"], "/fix", m))
    for r in rows(d / "mag.csv"):
        b = [float(r[k]) * 1e-6 for k in ("mx", "my", "mz")]
        m = T["sensor_msgs/msg/MagneticField"](header=header(r["t"], "imu_link"), magnetic_field=vec(b[0], -b[1], -b[2]), magnetic_field_covariance=zeros9)
        messages.append((r["t"], "/imu/mag", m))
    for r in rows(d / "baro.csv"):
        m = T["sensor_msgs/msg/FluidPressure"](header=header(r["t"], "baro"), fluid_pressure=float(r["pressure"]), variance=0.0)
        messages.append((r["t"], "/pressure", m))
    messages.sort(key=lambda x: float(x[0]))
    with Writer(a.bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {}
        for topic, typ in [("/imu/data", "sensor_msgs/msg/Imu"), ("/imu/raw", "sensor_msgs/msg/Imu"), ("/fix", "sensor_msgs/msg/NavSatFix"), ("/imu/mag", "sensor_msgs/msg/MagneticField"), ("/pressure", "sensor_msgs/msg/FluidPressure")]:
            conns[topic] = w.add_connection(topic, typ, typestore=ts)
        for t, topic, m in messages:
            w.write(conns[topic], a.start_ns + round(float(t) * 1e9), ts.serialize_cdr(m, m.__msgtype__))
    print(f"{len(messages)} messages")


if __name__ == "__main__":
    main()
