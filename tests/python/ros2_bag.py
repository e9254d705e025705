#!/usr/bin/env python3
"""Writes a ROS 2 bag (MCAP, CDR) of one depth capture, as `ros2 bag record`
would: sensor_msgs/msg/Image (16UC1, millimetres) on /camera/depth/image_rect_raw
and sensor_msgs/msg/CameraInfo on /camera/depth/camera_info, serialised by
mcap-ros2-support from the ROS 2 message definitions (an independent writer
for `foldsformer act --bag`'s reader; app/tests/robot.rs).

    python3 tests/python/ros2_bag.py DEPTH.png CALIBRATION.json OUT.mcap [--messages N]
"""

import json
import struct
import sys
import zlib

from mcap_ros2.writer import Writer

HEADER = """
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""

IMAGE = """std_msgs/Header header
uint32 height
uint32 width
string encoding
uint8 is_bigendian
uint32 step
uint8[] data
""" + HEADER

CAMERA_INFO = """std_msgs/Header header
uint32 height
uint32 width
string distortion_model
float64[] d
float64[9] k
float64[9] r
float64[12] p
uint32 binning_x
uint32 binning_y
sensor_msgs/RegionOfInterest roi
""" + HEADER + """================================================================================
MSG: sensor_msgs/RegionOfInterest
uint32 x_offset
uint32 y_offset
uint32 height
uint32 width
bool do_rectify
"""


def read_png16(path):
    """A 16-bit grey PNG's width, height and big-endian rows (no filter support beyond PNG's five)."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    at, idat, w = 8, b"", None
    while at < len(data):
        n, kind = struct.unpack(">I4s", data[at:at + 8])
        body = data[at + 8:at + 8 + n]
        if kind == b"IHDR":
            w, h, depth, colour = struct.unpack(">IIBB", body[:10])
            assert depth == 16 and colour == 0, "the PNG must be 16-bit grey"
        elif kind == b"IDAT":
            idat += body
        at += 12 + n
    raw = zlib.decompress(idat)
    stride, bpp = w * 2, 2
    rows, prev = [], bytearray(stride)
    for v in range(h):
        f = raw[v * (stride + 1)]
        line = bytearray(raw[v * (stride + 1) + 1:(v + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    return w, h, b"".join(rows)


def main():
    args = sys.argv[1:]
    messages = 1
    if "--messages" in args:
        i = args.index("--messages")
        messages = int(args[i + 1])
        del args[i:i + 2]
    png, calibration, out = args
    w, h, big_endian = read_png16(png)
    cal = json.load(open(calibration))
    # ROS depth images are little-endian 16UC1 here (is_bigendian 0).
    little = bytearray(big_endian)
    little[0::2], little[1::2] = big_endian[1::2], big_endian[0::2]
    with open(out, "wb") as f:
        writer = Writer(f)
        image = writer.register_msgdef("sensor_msgs/msg/Image", IMAGE)
        info = writer.register_msgdef("sensor_msgs/msg/CameraInfo", CAMERA_INFO)
        for k in range(messages):
            t = 1_700_000_000_000_000_000 + k * 33_000_000
            header = {"stamp": {"sec": t // 10**9, "nanosec": t % 10**9}, "frame_id": "camera_depth_optical_frame"}
            fx, fy, cx, cy = cal["fx"], cal["fy"], cal["cx"], cal["cy"]
            writer.write_message("/camera/depth/camera_info", info, {
                "header": header, "height": h, "width": w, "distortion_model": "plumb_bob",
                "d": [0.0] * 5, "k": [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
                "r": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                "p": [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
                "binning_x": 0, "binning_y": 0,
                "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": False},
            }, log_time=t, publish_time=t)
            writer.write_message("/camera/depth/image_rect_raw", image, {
                "header": header, "height": h, "width": w, "encoding": "16UC1", "is_bigendian": 0,
                "step": w * 2, "data": bytes(little),
            }, log_time=t, publish_time=t)
        writer.finish()


if __name__ == "__main__":
    main()
