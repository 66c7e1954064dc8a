"""The model file's checksum (docs/formats.md, "Model files"): the lowercase hex SHA-256 of
every byte of the ONNX file, appended as one more metadata entry, `knack_sha256`, which is the
file's last protobuf field. knack verifies it before it reads the graph.

    python -m knack_train.stamp MODEL.onnx [MODEL.onnx ...]

stamps files exported without one, or edited after export (their old checksum entry is
dropped). A file whose checksum is good is left as it is."""
import hashlib
import os
import sys

KEY = b"knack_sha256"
METADATA_FIELD = 14


def varint(n):
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        out.append(b | (0x80 if n else 0))
        if not n:
            return bytes(out)


def string_field(number, data):
    return varint(number << 3 | 2) + varint(len(data)) + data


def entry(data):
    """The checksum entry for `data`, the bytes it covers."""
    digest = hashlib.sha256(data).hexdigest().encode()
    return string_field(METADATA_FIELD, string_field(1, KEY) + string_field(2, digest))


def stamped(data):
    """`data` with a good checksum entry as its last field: `data` itself if it has one."""
    for cut in range(len(data) - 1, max(len(data) - 128, -1), -1):
        if data[cut:] == entry(data[:cut]):
            return data
    if KEY in data:
        import onnx

        model = onnx.load_from_string(data)
        keep = [p for p in model.metadata_props if p.key != KEY.decode()]
        del model.metadata_props[:]
        model.metadata_props.extend(keep)
        data = model.SerializeToString()
    return data + entry(data)


def stamp(path):
    """Stamps the file at `path` in place, atomically."""
    with open(path, "rb") as f:
        data = f.read()
    out = stamped(data)
    if out is data:
        return False
    tmp = f"{path}.stamp-{os.getpid()}"
    with open(tmp, "wb") as f:
        f.write(out)
    os.replace(tmp, path)
    return True


def main():
    for path in sys.argv[1:]:
        print(f"{path}: {'stamped' if stamp(path) else 'already stamped, checksum good'}")


if __name__ == "__main__":
    main()
