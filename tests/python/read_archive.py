"""Reads an episode archive with Python's own MCAP reader and protobuf
decoders (pip install mcap mcap-protobuf-support), without our code, and
checks that every channel decodes. Prints one JSON line of message counts.

    python3 tests/python/read_archive.py FILE.mcap
"""
import json
import sys

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory


def main(path):
    counts = {}
    factory = DecoderFactory()
    with open(path, "rb") as f:
        reader = make_reader(f)
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        assert "foldsformer.run" in meta, f"no run metadata: {meta}"
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.message_encoding == "json":
                assert schema.encoding == "jsonschema"
                assert isinstance(json.loads(message.data), dict), channel.topic
                continue
            if channel.topic == "/sim/solver_state":
                # Our own bytes (no schema): a version byte, then the state.
                assert channel.message_encoding == "application/x-foldsformer-solver-state"
                assert channel.schema_id == 0 and message.data[0] == 1, channel.topic
                continue
            assert channel.message_encoding == "protobuf", channel.message_encoding
            decode = factory.decoder_for(channel.message_encoding, schema)
            assert decode is not None, channel.topic
            proto = decode(message.data)
            if schema.name == "foxglove.RawImage":
                bpp = {"32FC1": 4, "mono8": 1, "rgb8": 3}[proto.encoding]
                assert len(proto.data) == proto.width * proto.height * bpp, channel.topic
                assert proto.step == proto.width * bpp
            elif schema.name == "foxglove.PointCloud":
                assert proto.point_stride == 12 and [f.name for f in proto.fields] == ["x", "y", "z"]
                assert len(proto.data) % 12 == 0
            elif schema.name == "foxglove.CameraCalibration":
                assert len(proto.K) == 9 and proto.width == proto.height
            else:
                raise AssertionError(f"unexpected schema {schema.name}")
    print(json.dumps({"counts": counts, "metadata": meta["foldsformer.run"]}))


if __name__ == "__main__":
    main(sys.argv[1])
