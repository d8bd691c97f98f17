"""Plain data over a pipe: what the grader's two sides say to each other.

The teacher's tests (the trusted side) and the student's code (a process of its own, in a
sandbox) exchange messages of plain data only: None, booleans, numbers, strings, NumPy arrays
of numbers, booleans or text, and lists, tuples and string-keyed dicts of these. A message is
an .npz archive read with `np.load(..., allow_pickle=False)`, its shape in a JSON string, so
that nothing the student's side writes can carry code to the side that records the grade.

    send(fd, {"call": "ex1_update_by_hand", "inputs": {}})
    message = receive(fd, deadline=time.monotonic() + 60)  # ValueError if not plain data
"""

import io
import json
import os
import select
import struct
import time
import zipfile

import numpy as np

LIMIT = 64 * 2**20  # bytes of one message: far above any exercise's outputs
KINDS = "biufcUS"  # the dtype kinds of a plain array: no objects, no records, no times


def encode(value):
    """The bytes of `value` (plain data, else ValueError)."""
    arrays = []

    def shape_of(x):
        if isinstance(x, (np.ndarray, np.generic)):  # first: np.float64 is also a float
            if x.dtype.kind not in KINDS:
                raise ValueError(f"an array of {x.dtype} is not plain data")
            arrays.append(np.asarray(x))
            return {"$a": len(arrays) - 1, "scalar": isinstance(x, np.generic)}
        if isinstance(x, (list, tuple)):
            return {"$t" if isinstance(x, tuple) else "$l": [shape_of(y) for y in x]}
        if isinstance(x, dict):
            if not all(isinstance(k, str) for k in x):
                raise ValueError("a dict with keys that are not strings is not plain data")
            return {"$d": {k: shape_of(v) for k, v in x.items()}}
        if x is None or isinstance(x, (bool, int, float, str)):
            return x
        raise ValueError(f"a {type(x).__name__} is not plain data")

    text = json.dumps(shape_of(value))
    out = io.BytesIO()
    np.savez(out, shape=np.array(text), **{f"a{i}": a for i, a in enumerate(arrays)})
    return out.getvalue()


def decode(data):
    """The value whose bytes are `data`; ValueError if they are not a message of plain data."""
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:  # stored, as np.savez writes: no zip bomb
            if any(i.compress_type != zipfile.ZIP_STORED for i in z.infolist()):
                raise ValueError("compressed")
        with np.load(io.BytesIO(data), allow_pickle=False) as archive:
            arrays = {name: archive[name] for name in archive.files}
        shape = json.loads(str(arrays.pop("shape")))
    except Exception as e:  # whatever the bytes are, the answer is one kind of error
        raise ValueError(f"not a message of plain data ({type(e).__name__})") from None

    def value_of(x):
        if not isinstance(x, dict):
            return x
        if "$a" in x:
            a = arrays[f"a{int(x['$a'])}"]
            if a.dtype.kind not in KINDS:
                raise ValueError(f"an array of {a.dtype} is not plain data")
            return a[()] if x.get("scalar") else a
        if "$t" in x:
            return tuple(value_of(y) for y in x["$t"])
        if "$l" in x:
            return [value_of(y) for y in x["$l"]]
        if "$d" in x:
            return {str(k): value_of(v) for k, v in x["$d"].items()}
        raise ValueError("not a message of plain data (an unknown part)")

    try:
        return value_of(shape)
    except (KeyError, TypeError, AttributeError, RecursionError):
        raise ValueError("not a message of plain data (a broken part)") from None


def send(fd, value):
    """Write one message to the file descriptor `fd`: its length (8 bytes), then its bytes."""
    data = encode(value)
    view = memoryview(struct.pack("<Q", len(data)) + data)
    while view:
        view = view[os.write(fd, view) :]


def receive(fd, limit=LIMIT, deadline=None):
    """Read one message from `fd`. EOFError if the other side has gone, TimeoutError past
    `deadline` (time.monotonic()), ValueError if it is too long or not plain data."""
    (size,) = struct.unpack("<Q", _read(fd, 8, deadline))
    if size > limit:
        raise ValueError(f"a message of {size} bytes, more than the {limit} allowed")
    return decode(_read(fd, size, deadline))


def _read(fd, n, deadline):
    chunks, left = [], n
    while left:
        if deadline is not None:
            wait = deadline - time.monotonic()
            if wait <= 0 or not select.select([fd], [], [], wait)[0]:
                raise TimeoutError("no answer in time")
        chunk = os.read(fd, min(left, 2**20))
        if not chunk:
            raise EOFError("the other side closed the pipe")
        chunks.append(chunk)
        left -= len(chunk)
    return b"".join(chunks)
