#!/usr/bin/env python3
"""A client of `foldsformer serve` for a robot script: copy `act` into yours.

Standard library only. A depth capture goes in as the bytes of a 16-bit PNG
(millimetres) or as a NumPy array; the answer says where to grasp and where
to put the cloth down, in the capture's pixels and camera frame (metres),
and in the robot's base frame when you give `base_from_camera`.

    python3 tools/robot/client.py --depth depth.png --mask mask.png \
        --calibration calibration.json --task double-triangle --step 1

The protocol is in docs/ROBOT.md#serve.
"""

import argparse
import base64
import json
import sys
import urllib.error
import urllib.request


def act(url, depth, mask, intrinsics, task=None, step=1, client="robot", token=None,
        keep_frame=True, table_plane=None, base_from_camera=None, timeout_s=30.0):
    """Asks the server where to pick and place.

    depth: the bytes of a 16-bit PNG in millimetres, or a NumPy array
      (H x W) of float32 metres or uint16 millimetres.
    mask: the bytes of a PNG, or a NumPy array (H x W), non-zero on the cloth.
    intrinsics: dict with fx, fy, cx, cy (pixels).
    Returns the answer as a dict; raises RuntimeError with the server's
    message when it refuses.
    """
    body = {
        "client": client,
        "step": step,
        "intrinsics": {k: float(intrinsics[k]) for k in ("fx", "fy", "cx", "cy")},
        "depth": _image(depth, depth=True),
        "mask": _image(mask, depth=False),
        "keep_frame": keep_frame,
    }
    if task:
        body["task"] = task
    if table_plane:
        body["table_plane"] = table_plane
    if base_from_camera:
        body["base_from_camera"] = base_from_camera
    return _post(url.rstrip("/") + "/v1/act", body, token, timeout_s)


def reset(url, client="robot", token=None):
    """Forgets the client's state (a new cloth: its first step's frame)."""
    return _post(url.rstrip("/") + "/v1/reset", {"client": client}, token, 10.0)


def _image(value, depth):
    if isinstance(value, (bytes, bytearray)):
        return {"png_base64": base64.b64encode(value).decode("ascii")}
    h, w = value.shape[:2]
    kind = value.dtype.kind + str(value.dtype.itemsize)
    if depth:
        fmt = {"f4": "f32_m", "u2": "u16_mm"}.get(kind)
        if fmt is None:
            raise ValueError("depth arrays are float32 metres or uint16 millimetres, not %s" % value.dtype)
        data = value.astype("<f4" if fmt == "f32_m" else "<u2").tobytes()
    else:
        fmt, data = "u8", (value != 0).astype("u1").tobytes()
    return {"format": fmt, "width": int(w), "height": int(h), "data_base64": base64.b64encode(data).decode("ascii")}


def _post(url, body, token, timeout_s):
    data = json.dumps(body).encode()
    headers = {"Content-Type": "application/json"}
    if token:
        headers["Authorization"] = "Bearer " + token
    request = urllib.request.Request(url, data=data, headers=headers, method="POST")
    try:
        with urllib.request.urlopen(request, timeout=timeout_s) as response:
            return json.loads(response.read())
    except urllib.error.HTTPError as e:
        try:
            why = json.loads(e.read()).get("error", "")
        except ValueError:
            why = ""
        raise RuntimeError("the server refused (%d): %s" % (e.code, why)) from None


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--url", default="http://127.0.0.1:8765")
    p.add_argument("--depth", required=True, help="16-bit PNG in millimetres")
    p.add_argument("--mask", required=True, help="PNG, non-zero on the cloth")
    p.add_argument("--calibration", required=True, help="JSON with fx, fy, cx, cy (and optionally table_plane, base_from_camera)")
    p.add_argument("--task")
    p.add_argument("--step", type=int, default=1)
    p.add_argument("--client", default="robot")
    p.add_argument("--token")
    a = p.parse_args()
    with open(a.calibration) as f:
        cal = json.load(f)
    with open(a.depth, "rb") as f:
        depth = f.read()
    with open(a.mask, "rb") as f:
        mask = f.read()
    try:
        answer = act(a.url, depth, mask, cal, task=a.task, step=a.step, client=a.client, token=a.token,
                     table_plane=cal.get("table_plane"), base_from_camera=cal.get("base_from_camera"))
    except (RuntimeError, OSError) as e:
        print("client.py: %s" % e, file=sys.stderr)
        return 1
    print(json.dumps(answer))
    return 0


if __name__ == "__main__":
    sys.exit(main())
