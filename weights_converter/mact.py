"""Writer and reader of the .mact container (layout: src/io/mact.h).

Pure numpy + the standard library. The storage conversions here are the
reference for the C++ side: f16 and bf16 round to nearest even, Q8_0 follows
multiact::quantize_row_q8_0_ref bit for bit (see quantize_q8_0).
"""
import mmap
import os
import struct
import zlib

import numpy as np

MAGIC = b"MACT"
VERSION = 1
HEADER_BYTES = 64
DEFAULT_ALIGNMENT = 64
QK8_0 = 32

# kv types and tensor types, as numbered in src/io/mact.h and src/core/common.h
KV_U8, KV_I32, KV_U32, KV_F32, KV_U64, KV_F64, KV_BOOL, KV_STR, KV_ARR = range(9)
KV_NAMES = {"u8": KV_U8, "i32": KV_I32, "u32": KV_U32, "f32": KV_F32, "u64": KV_U64, "f64": KV_F64,
            "bool": KV_BOOL, "str": KV_STR}
_KV_SCALAR = {KV_U8: "<u1", KV_I32: "<i4", KV_U32: "<u4", KV_F32: "<f4", KV_U64: "<u8", KV_F64: "<f8",
              KV_BOOL: "<u1"}
_NP_TO_KV = {np.dtype(np.float32): KV_F32, np.dtype(np.float64): KV_F64, np.dtype(np.int32): KV_I32,
             np.dtype(np.uint32): KV_U32, np.dtype(np.uint64): KV_U64, np.dtype(np.uint8): KV_U8,
             np.dtype(np.bool_): KV_BOOL}

STORAGES = ("f32", "f16", "bf16", "q8_0")
TYPE_ID = {"f32": 0, "f16": 1, "bf16": 2, "q8_0": 3}
TYPE_NAME = {v: k for k, v in TYPE_ID.items()}

# One Q8_0 block: f16 scale then 32 int8 (34 bytes, packed, little-endian).
Q8_0_DTYPE = np.dtype([("d", "<f2"), ("qs", "i1", (QK8_0,))])
assert Q8_0_DTYPE.itemsize == 34


class MactError(ValueError):
    """A malformed container or an argument the format cannot store."""


def _align_up(x, a):
    return (x + a - 1) // a * a


# ---------------------------------------------------------------- storage conversions
def f32_to_bf16_bits(a):
    """float32 -> bfloat16 bits, round to nearest even; NaN stays a quiet NaN (as multiact::f32_to_bf16)."""
    x = np.ascontiguousarray(a, dtype=np.float32).view(np.uint32)
    lsb = (x >> np.uint32(16)) & np.uint32(1)
    r = ((x + np.uint32(0x7FFF) + lsb) >> np.uint32(16)).astype(np.uint16)
    nan = (x & np.uint32(0x7FFFFFFF)) > np.uint32(0x7F800000)
    if nan.any():
        r[nan] = ((x[nan] >> np.uint32(16)) | np.uint32(0x40)).astype(np.uint16)
    return r


def bf16_bits_to_f32(b):
    return (np.asarray(b, dtype=np.uint16).astype(np.uint32) << np.uint32(16)).view(np.float32)


def quantize_q8_0(a):
    """Reference Q8_0 of a float32 array whose last dim is a multiple of 32.

    Same arithmetic as multiact::quantize_row_q8_0_ref: amax in float32, d = amax/127
    (float32 division), id = 1/d in float32, q = lround(x*id) with the product in
    float32 and round-half-away-from-zero; d is stored as f16 (nearest even).
    Returns a Q8_0_DTYPE array of shape a.shape[:-1] + (a.shape[-1] // 32,).
    """
    a = np.ascontiguousarray(a, dtype=np.float32)
    if a.ndim < 1 or a.shape[-1] % QK8_0 != 0:
        raise MactError("q8_0 needs the last dim to be a multiple of 32, got shape %s" % (a.shape,))
    x = a.reshape(-1, QK8_0)
    amax = np.abs(x).max(axis=1)
    d = amax / np.float32(127.0)
    with np.errstate(divide="ignore"):
        inv = np.where(d != 0, np.float32(1.0) / np.where(d != 0, d, np.float32(1.0)), np.float32(0.0)).astype(np.float32)
    p = (x * inv[:, None]).astype(np.float64)  # the float32 product, widened exactly
    q = np.sign(p) * np.floor(np.abs(p) + 0.5)  # lround: half away from zero, exact in float64
    out = np.empty(x.shape[0], dtype=Q8_0_DTYPE)
    with np.errstate(over="ignore"):  # an overflowing scale becomes inf; encode_tensor rejects it
        out["d"] = d.astype(np.float16)
    out["qs"] = q.astype(np.int8)
    return out.reshape(a.shape[:-1] + (a.shape[-1] // QK8_0,))


def dequantize_q8_0(blocks, shape):
    """Q8_0 blocks -> float32 of `shape` (d as float32 times q, as multiact::dequantize_row_q8_0)."""
    b = np.asarray(blocks).reshape(-1)
    if b.dtype != Q8_0_DTYPE:
        b = np.frombuffer(np.ascontiguousarray(b).tobytes(), dtype=Q8_0_DTYPE)
    y = b["d"].astype(np.float32)[:, None] * b["qs"].astype(np.float32)
    return y.reshape(shape)


def storage_bytes(shape, storage):
    n = int(np.prod(shape, dtype=np.int64)) if len(shape) else 1
    if storage == "f32":
        return 4 * n
    if storage in ("f16", "bf16"):
        return 2 * n
    if storage == "q8_0":
        return n // QK8_0 * Q8_0_DTYPE.itemsize
    raise MactError("unknown storage type %r (use one of %s)" % (storage, ", ".join(STORAGES)))


def encode_tensor(a, storage, name="tensor"):
    """float32 array -> the bytes the container stores. Rejects values the type cannot hold."""
    a = np.ascontiguousarray(a, dtype=np.float32)
    if not np.isfinite(a).all():
        raise MactError("tensor '%s' has NaN or Inf values" % name)
    if storage == "f32":
        return a.astype("<f4", copy=False).tobytes()
    if storage == "f16":
        if a.size and np.abs(a).max() > 65504.0:
            raise MactError("tensor '%s': |x| = %g exceeds the f16 range" % (name, float(np.abs(a).max())))
        return a.astype("<f2").tobytes()
    if storage == "bf16":
        return f32_to_bf16_bits(a).astype("<u2").tobytes()
    if storage == "q8_0":
        q = quantize_q8_0(a)
        if not np.isfinite(q["d"]).all():
            raise MactError("tensor '%s': a q8_0 scale overflows f16 (max |x| = %g)" % (name, float(np.abs(a).max())))
        return q.tobytes()
    raise MactError("unknown storage type %r (use one of %s)" % (storage, ", ".join(STORAGES)))


def decode_tensor(buf, storage, shape):
    """Stored bytes -> float32 array of `shape` (what the C++ side computes with)."""
    if storage == "f32":
        return np.frombuffer(buf, dtype="<f4").astype(np.float32).reshape(shape)
    if storage == "f16":
        return np.frombuffer(buf, dtype="<f2").astype(np.float32).reshape(shape)
    if storage == "bf16":
        return bf16_bits_to_f32(np.frombuffer(buf, dtype="<u2")).reshape(shape)
    if storage == "q8_0":
        return dequantize_q8_0(np.frombuffer(buf, dtype=Q8_0_DTYPE), shape)
    raise MactError("unknown storage type %r" % (storage,))


def storage_roundtrip(a, storage):
    """float32 array as the C++ side will see it after storing it as `storage`."""
    a = np.ascontiguousarray(a, dtype=np.float32)
    return decode_tensor(encode_tensor(a, storage), storage, a.shape)


# ---------------------------------------------------------------- writer
def _check_name(s, what, limit):
    b = s.encode("utf-8") if isinstance(s, str) else None
    if b is None or not (1 <= len(b) <= limit) or b"\x00" in b:
        raise MactError("%s %r must be 1..%d bytes of UTF-8 without NUL" % (what, s, limit))
    return b


def _encode_value(key, v, pos):
    """(type, payload bytes) of one metadata value; pos = file offset where the payload starts."""
    if isinstance(v, tuple) and len(v) == 2 and isinstance(v[0], str):
        t = KV_NAMES.get(v[0])
        if t is None or t == KV_STR:
            raise MactError("metadata '%s': unknown forced type %r" % (key, v[0]))
        val = v[1]
        if t == KV_BOOL:
            val = 1 if val else 0
        try:
            return t, np.array([val], dtype=_KV_SCALAR[t]).tobytes()
        except (OverflowError, ValueError) as e:
            raise MactError("metadata '%s': %r does not fit %s (%s)" % (key, val, v[0], e))
    if isinstance(v, (bool, np.bool_)):
        return KV_BOOL, struct.pack("<B", 1 if v else 0)
    if isinstance(v, (int, np.integer)):
        v = int(v)
        if 0 <= v <= 0xFFFFFFFF:
            return KV_U32, struct.pack("<I", v)
        if -0x80000000 <= v < 0:
            return KV_I32, struct.pack("<i", v)
        if 0 <= v <= 0xFFFFFFFFFFFFFFFF:
            return KV_U64, struct.pack("<Q", v)
        raise MactError("metadata '%s': integer %d does not fit u32/i32/u64" % (key, v))
    if isinstance(v, (float, np.floating)):
        return KV_F32, struct.pack("<f", float(v))
    if isinstance(v, str):
        b = v.encode("utf-8")
        return KV_STR, struct.pack("<I", len(b)) + b
    if isinstance(v, (list, np.ndarray)):
        head_len = 4 + 8
        pad = _align_up(pos + head_len, 8) - (pos + head_len)
        if isinstance(v, list):
            if not all(isinstance(s, str) for s in v):
                raise MactError("metadata '%s': lists must hold only strings (use an np.ndarray for numbers)" % key)
            parts = []
            for s in v:
                b = s.encode("utf-8")
                parts.append(struct.pack("<I", len(b)))
                parts.append(b)
            return KV_ARR, struct.pack("<IQ", KV_STR, len(v)) + b"\0" * pad + b"".join(parts)
        if v.ndim != 1:
            raise MactError("metadata '%s': arrays must be 1-D, got shape %s" % (key, v.shape))
        et = _NP_TO_KV.get(v.dtype)
        if et is None:
            raise MactError("metadata '%s': unsupported array dtype %s" % (key, v.dtype))
        data = np.ascontiguousarray(v).astype(_KV_SCALAR[et]).tobytes()
        return KV_ARR, struct.pack("<IQ", et, len(v)) + b"\0" * pad + data
    raise MactError("metadata '%s': cannot store a %s" % (key, type(v).__name__))


def write_mact(path, metadata, tensors, alignment=DEFAULT_ALIGNMENT):
    """Writes a container. metadata: dict key -> value; tensors: list of (name, array, storage).

    Returns {"file_size", "data_offset", "checksum", "tensors": {name: (storage, nbytes)}}.
    """
    if alignment < 8 or alignment & (alignment - 1):
        raise MactError("alignment must be a power of two >= 8")
    tables = bytearray()
    for key, v in metadata.items():
        kb = _check_name(key, "metadata key", 255)
        tables += struct.pack("<I", len(kb)) + kb
        t, payload = _encode_value(key, v, HEADER_BYTES + len(tables) + 4)
        tables += struct.pack("<I", t) + payload
    names = set()
    plan = []
    rel = 0
    for entry in tensors:
        name, a, storage = entry
        nb = _check_name(name, "tensor name", 127)
        if name in names:
            raise MactError("duplicate tensor name '%s'" % name)
        names.add(name)
        if storage not in TYPE_ID:
            raise MactError("tensor '%s': unknown storage type %r (use one of %s)" % (name, storage, ", ".join(STORAGES)))
        shape = tuple(int(s) for s in np.shape(a))
        if not 1 <= len(shape) <= 4 or min(shape) <= 0:
            raise MactError("tensor '%s': shape %s must have 1..4 positive dims" % (name, shape))
        if storage == "q8_0" and shape[-1] % QK8_0:
            raise MactError("tensor '%s': q8_0 needs the last dim (%d) to be a multiple of 32" % (name, shape[-1]))
        nbytes = storage_bytes(shape, storage)
        tables += struct.pack("<I", len(nb)) + nb + struct.pack("<II", TYPE_ID[storage], len(shape))
        tables += struct.pack("<%dQ" % len(shape), *shape) + struct.pack("<QQ", rel, nbytes)
        plan.append((name, a, storage, rel, nbytes))
        rel = _align_up(rel + nbytes, alignment)
    data_offset = _align_up(HEADER_BYTES + len(tables), alignment)
    tables += b"\0" * (data_offset - HEADER_BYTES - len(tables))
    data_size = rel
    file_size = data_offset + data_size
    crc = zlib.crc32(tables)
    # Written beside the target and renamed over it: a program that has the old
    # file mapped keeps a valid mapping (rewriting in place would SIGBUS it),
    # and a failed write leaves no partial container.
    tmp = "%s.tmp%d" % (path, os.getpid())
    try:
        crc = _write_body(tmp, tables, plan, data_size, crc, metadata, data_offset, file_size, alignment)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return {"file_size": file_size, "data_offset": data_offset, "checksum": crc & 0xFFFFFFFF,
            "tensors": {p[0]: (p[2], p[4]) for p in plan}}


def _write_body(path, tables, plan, data_size, crc, metadata, data_offset, file_size, alignment):
    with open(path, "wb") as f:
        f.write(b"\0" * HEADER_BYTES)
        f.write(tables)
        pos = 0
        for name, a, storage, off, nbytes in plan:
            if off > pos:
                pad = b"\0" * (off - pos)
                f.write(pad)
                crc = zlib.crc32(pad, crc)
                pos = off
            buf = encode_tensor(a, storage, name)
            assert len(buf) == nbytes
            f.write(buf)
            crc = zlib.crc32(buf, crc)
            pos += nbytes
        if data_size > pos:
            pad = b"\0" * (data_size - pos)
            f.write(pad)
            crc = zlib.crc32(pad, crc)
        f.seek(0)
        f.write(MAGIC + struct.pack("<III", VERSION, alignment, 0))
        f.write(struct.pack("<QQQQQ", len(metadata), len(plan), data_offset, data_size, file_size))
        f.write(struct.pack("<II", crc & 0xFFFFFFFF, 0))
        f.flush()
        os.fsync(f.fileno())
    return crc


# ---------------------------------------------------------------- reader
def parse_mact(buf, verify_checksum=True):
    """Parses a container held in a bytes-like object. Returns a dict with header fields,
    'kv': list of (key, type, elem, value) and 'tensors': list of dicts
    (name, storage, shape, offset (absolute), nbytes, info_offset). Raises MactError."""
    mv = memoryview(buf)
    size = len(mv)
    if size < HEADER_BYTES:
        raise MactError("truncated: %d bytes, smaller than the 64-byte header" % size)
    if bytes(mv[:4]) != MAGIC:
        raise MactError("bad magic %r" % bytes(mv[:4]))
    version, alignment, _ = struct.unpack_from("<III", mv, 4)
    if version != VERSION:
        raise MactError("format version %d, this reader reads version %d" % (version, VERSION))
    n_kv, n_tensors, data_offset, data_size, file_size = struct.unpack_from("<QQQQQ", mv, 16)
    (stored_crc,) = struct.unpack_from("<I", mv, 56)
    if file_size != size or data_offset + data_size != file_size or data_offset % alignment:
        raise MactError("header sizes do not match the %d-byte file" % size)
    pos = HEADER_BYTES

    def take(fmt):
        nonlocal pos
        n = struct.calcsize(fmt)
        if pos + n > data_offset:
            raise MactError("tables run past the data section")
        v = struct.unpack_from(fmt, mv, pos)
        pos += n
        return v

    def take_bytes(n):
        nonlocal pos
        if pos + n > data_offset:
            raise MactError("tables run past the data section")
        b = bytes(mv[pos:pos + n])
        pos += n
        return b

    kvs = []
    for _ in range(n_kv):
        (klen,) = take("<I")
        key = take_bytes(klen).decode("utf-8")
        (t,) = take("<I")
        elem = None
        if t == KV_STR:
            (n,) = take("<I")
            val = take_bytes(n).decode("utf-8")
        elif t == KV_ARR:
            elem, count = take("<IQ")
            pos = _align_up(pos, 8)
            if elem == KV_STR:
                val = []
                for _ in range(count):
                    (n,) = take("<I")
                    val.append(take_bytes(n).decode("utf-8"))
            elif elem in _KV_SCALAR:
                dt = np.dtype(_KV_SCALAR[elem])
                val = np.frombuffer(take_bytes(count * dt.itemsize), dtype=dt).copy()
                if elem == KV_BOOL:
                    val = val.astype(bool)
                else:
                    val = val.astype(dt.newbyteorder("="))
            else:
                raise MactError("metadata '%s': unknown array element type %d" % (key, elem))
        elif t in _KV_SCALAR:
            dt = np.dtype(_KV_SCALAR[t])
            raw = np.frombuffer(take_bytes(dt.itemsize), dtype=dt)[0]
            val = bool(raw) if t == KV_BOOL else (float(raw) if t in (KV_F32, KV_F64) else int(raw))
        else:
            raise MactError("metadata '%s': unknown type %d" % (key, t))
        kvs.append((key, t, elem, val))
    tinfo = []
    for _ in range(n_tensors):
        info_offset = pos
        (nlen,) = take("<I")
        name = take_bytes(nlen).decode("utf-8")
        t, ndim = take("<II")
        if t not in TYPE_NAME or not 1 <= ndim <= 4:
            raise MactError("tensor '%s': bad type %d or ndim %d" % (name, t, ndim))
        shape = take("<%dQ" % ndim)
        rel, nbytes = take("<QQ")
        if nbytes != storage_bytes(shape, TYPE_NAME[t]) or rel + nbytes > data_size:
            raise MactError("tensor '%s': bad size or offset" % name)
        tinfo.append({"name": name, "storage": TYPE_NAME[t], "shape": tuple(shape), "offset": data_offset + rel,
                      "nbytes": nbytes, "info_offset": info_offset})
    crc = zlib.crc32(mv[HEADER_BYTES:]) & 0xFFFFFFFF
    if verify_checksum and crc != stored_crc:
        raise MactError("checksum mismatch: stored %08x, computed %08x" % (stored_crc, crc))
    return {"version": version, "alignment": alignment, "n_kv": n_kv, "n_tensors": n_tensors,
            "data_offset": data_offset, "data_size": data_size, "file_size": file_size, "checksum": stored_crc,
            "tables_end": pos, "kv": kvs, "tensors": tinfo}


def read_mact(path, verify_checksum=True):
    """-> (metadata dict, {name: float32 array (dequantized)}, {name: storage})."""
    with open(path, "rb") as f:
        size = f.seek(0, 2)
        if size == 0:
            raise MactError("%s is empty" % path)
        with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as m:
            info = parse_mact(m, verify_checksum)
            meta = {k: v for k, _, _, v in info["kv"]}
            arrays, storages = {}, {}
            for t in info["tensors"]:
                buf = m[t["offset"]:t["offset"] + t["nbytes"]]
                arrays[t["name"]] = decode_tensor(buf, t["storage"], t["shape"])
                storages[t["name"]] = t["storage"]
    return meta, arrays, storages
