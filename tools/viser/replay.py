"""Replays a Foldsformer episode archive (MCAP) into a viser scene.

    pip install viser mcap mcap-protobuf-support
    python3 tools/viser/replay.py recordings/RUN-ID/TASK.mcap [--port 8080] [--follow]

Open the printed address in a browser: the cloth's particles in 3-D
(coloured by height), the depth image, and the policy's pick and place
heatmaps when the archive has them, with a slider over the observations
(0 is the start, k the state after action k). `--check` builds the scene,
moves the slider through every observation and exits (used by the tests).

`--follow` watches an archive while it is written (the program writes
NAME.part and renames it NAME when the episode ends): each completed step
appears as it lands, the slider grows and jumps to it, until the file is
finished. With `--check` it exits then, printing what it saw.
"""
import argparse
import sys
import time

import numpy as np
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def messages_so_far(path):
    """(schema, channel, message) of a file that may still be being
    written: records in file order up to where it breaks off."""
    from mcap.records import Channel, Schema, Message
    from mcap.stream_reader import StreamReader

    schemas, channels, out = {}, {}, []
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message) and record.channel_id in channels:
                    channel = channels[record.channel_id]
                    out.append((schemas.get(channel.schema_id), channel, record))
        except Exception:  # the part not written yet
            pass
    return out


def load(path, partial=False):
    """Observations (depth, mask, particles) and per-step heatmaps, in order.
    With `partial`, a file still being written: its completed observations."""
    obs, heat, actions = [], {}, []
    current = {}
    factory = DecoderFactory()
    with open(path, "rb") as f:
        if partial:
            messages = messages_so_far(path)
        else:
            messages = make_reader(f).iter_messages()
        for schema, channel, message in messages:
            if channel.message_encoding == "json":
                if channel.topic == "/actions":
                    import json

                    actions.append(json.loads(message.data))
                continue
            if channel.message_encoding != "protobuf":
                continue  # the solver's state: bytes only the workbench reads
            proto = factory.decoder_for(channel.message_encoding, schema)(message.data)
            if channel.topic == "/camera/depth":
                current["depth"] = np.frombuffer(proto.data, dtype="<f4").reshape(proto.height, proto.width)
            elif channel.topic == "/camera/mask":
                current["mask"] = np.frombuffer(proto.data, dtype=np.uint8).reshape(proto.height, proto.width)
            elif channel.topic == "/cloth/particles":
                current["points"] = np.frombuffer(proto.data, dtype="<f4").reshape(-1, 3)
                obs.append(current)
                current = {}
            elif channel.topic in ("/policy/pick_heatmap", "/policy/place_heatmap"):
                img = np.frombuffer(proto.data, dtype=np.uint8).reshape(proto.height, proto.width)
                heat.setdefault(len(obs) - 1, {})[channel.topic.split("/")[-1]] = img
    if not obs and not partial:
        sys.exit(f"{path}: no observations: not a Foldsformer episode archive")
    return obs, heat, actions


def follow_path(path):
    """The file being written (NAME.part) until NAME exists; None before either."""
    import os

    if os.path.exists(path):
        return path, True
    if os.path.exists(path + ".part"):
        return path + ".part", False
    return None, False


def depth_image(depth):
    """Height above the table as a grey image (white is high)."""
    h = np.clip((0.65 - depth) / 0.05, 0.0, 1.0)
    g = (h * 255).astype(np.uint8)
    return np.stack([g, g, g], axis=-1)


def heat_image(depth, heat):
    """A heatmap in red over the grey depth image."""
    base = depth_image(depth).astype(np.float32)
    if heat.shape != depth.shape:
        k = depth.shape[0] // heat.shape[0]
        heat = np.kron(heat, np.ones((k, k), dtype=np.uint8))
    a = heat.astype(np.float32)[..., None] / 255.0
    red = np.zeros_like(base)
    red[..., 0] = 255
    return (base * (1 - a) + red * a).astype(np.uint8)


def height_colours(points):
    z = points[:, 2]
    t = np.clip(z / max(float(z.max()), 1e-6), 0.0, 1.0)
    return np.stack([255 * t, 80 + 100 * (1 - t), 255 * (1 - t)], axis=-1).astype(np.uint8)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("archive")
    ap.add_argument("--port", type=int, default=8080)
    ap.add_argument("--check", action="store_true", help="build the scene, step through it, exit")
    ap.add_argument("--follow", action="store_true", help="watch the archive while it is written")
    ap.add_argument("--timeout", type=float, default=600.0, help="with --follow: give up after this many seconds")
    args = ap.parse_args()
    if args.follow:
        return follow(args)
    obs, heat, actions = load(args.archive)

    import viser

    server = viser.ViserServer(host="127.0.0.1", port=args.port, verbose=not args.check)
    cloud = server.scene.add_point_cloud(
        "/cloth/particles", obs[0]["points"], height_colours(obs[0]["points"]), point_size=0.004
    )
    slider = server.gui.add_slider("observation", min=0, max=len(obs) - 1, step=1, initial_value=0)
    depth_gui = server.gui.add_image(depth_image(obs[0]["depth"]), label="depth")
    pick_gui = server.gui.add_image(depth_image(obs[0]["depth"]), label="pick heatmap (before the next action)")
    place_gui = server.gui.add_image(depth_image(obs[0]["depth"]), label="place heatmap")
    text = server.gui.add_markdown("")

    def show(k):
        o = obs[k]
        cloud.points = o["points"]
        cloud.colors = height_colours(o["points"])
        depth_gui.image = depth_image(o["depth"])
        h = heat.get(k, {})
        pick_gui.image = heat_image(o["depth"], h["pick_heatmap"]) if "pick_heatmap" in h else depth_image(o["depth"])
        place_gui.image = heat_image(o["depth"], h["place_heatmap"]) if "place_heatmap" in h else depth_image(o["depth"])
        if k < len(actions):
            a = actions[k]
            text.content = f"next action: pick {a['pick_px']} -> place {a['place_px']} px"
        else:
            text.content = "the final state"

    slider.on_update(lambda _: show(int(slider.value)))
    show(0)
    if args.check:
        for k in range(len(obs)):
            show(k)
        print(f"ok: {len(obs)} observations, {len(heat)} steps with heatmaps")
        server.stop()
        return
    print(f"viser: http://127.0.0.1:{args.port} (Ctrl-C to quit)")
    while True:
        time.sleep(1.0)


def follow(args):
    """Shows each completed step of an archive as it is written."""
    import viser

    started = time.time()
    seen = []  # observation counts as they grew
    server, cloud, slider, depth_gui, text = None, None, None, None, None
    while True:
        path, finished = follow_path(args.archive)
        if path is None:
            if time.time() - started > args.timeout:
                sys.exit(f"{args.archive}: nothing written there (nor {args.archive}.part) in {args.timeout:.0f} s")
            time.sleep(0.2)
            continue
        obs, heat, actions = load(path, partial=not finished)
        if obs and (not seen or len(obs) != seen[-1]):
            seen.append(len(obs))
            if server is None:
                server = viser.ViserServer(host="127.0.0.1", port=args.port, verbose=not args.check)
                cloud = server.scene.add_point_cloud(
                    "/cloth/particles", obs[0]["points"], height_colours(obs[0]["points"]), point_size=0.004
                )
                depth_gui = server.gui.add_image(depth_image(obs[0]["depth"]), label="depth")
                text = server.gui.add_markdown("")
                if not args.check:
                    print(f"viser: http://127.0.0.1:{args.port} (following {args.archive}; Ctrl-C to quit)")
            last = len(obs) - 1
            if slider is not None:
                slider.remove()
            slider = server.gui.add_slider("observation", min=0, max=max(last, 1), step=1, initial_value=last)
            o = obs[last]
            cloud.points = o["points"]
            cloud.colors = height_colours(o["points"])
            depth_gui.image = depth_image(o["depth"])
            done = "the episode is finished" if finished else "being written"
            text.content = f"{len(obs)} observations, {len(actions)} actions so far ({done})"

            def show(_, obs=obs):
                k = min(int(slider.value), len(obs) - 1)
                cloud.points = obs[k]["points"]
                cloud.colors = height_colours(obs[k]["points"])
                depth_gui.image = depth_image(obs[k]["depth"])

            slider.on_update(show)
        if finished:
            if args.check:
                print(f"ok: followed {' -> '.join(str(n) for n in seen)} observations; finished")
                if server is not None:
                    server.stop()
                return
            while True:
                time.sleep(1.0)
        if time.time() - started > args.timeout:
            sys.exit(f"{args.archive}: not finished after {args.timeout:.0f} s")
        time.sleep(0.2)


if __name__ == "__main__":
    main()
