"""Artifact I/O: the one place that touches files. Atomic writes, checked reads, no pickle.

Every write goes to a temporary file in the destination folder and is moved into place with
``os.replace``, so a killed stage never leaves a half-written artifact. Parquet files are written
without timestamps, so the same data gives the same bytes.
"""

from __future__ import annotations

import hashlib
import io as io_module
import json
import math
import os
import stat
import tempfile
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .errors import ConfigError, MissingArtifactError

if TYPE_CHECKING:
    import pandas as pd

# pandas and pyarrow are imported where a table is read or written: a stage whose command line is
# refused (settings import this module) then starts in a third less time.

_UMASK = os.umask(0)
os.umask(_UMASK)

SAMPLE_COLUMNS = {"t_s": "float", "vref_v": "float", "vc_v": "float", "il_a": "float", "s_opt": "int"}


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` exists (a lock's or a build folder's owner; another user's counts)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def check_target(path, key: str = "output") -> None:
    """Refuse a write target that exists and is not a regular file or a link (one line).

    The atomic write replaces whatever is at ``path``: a device node (``/dev/null``, ``/dev/full``),
    a FIFO, a socket or a folder would be replaced by a plain file. A link is replaced itself,
    never what it points to."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return
    except OSError:
        return  # unreadable parent etc.: the write itself says why
    if not (stat.S_ISREG(mode) or stat.S_ISLNK(mode)):
        kind = "a folder" if stat.S_ISDIR(mode) else "a device, FIFO or socket"
        raise ConfigError(
            key, str(path), f"a regular file or a new path (this is {kind}; it is never replaced)"
        )


def _atomic(path: Path, write) -> Path:
    path = Path(path)
    check_target(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; artifacts are ordinary files
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_parquet(df: pd.DataFrame, path) -> Path:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False)
    return _atomic(path, lambda tmp: pq.write_table(table, tmp, compression="zstd"))


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.floating, float)):
        x = float(obj)
        return x if math.isfinite(x) else None  # strict JSON has no NaN/inf
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def dumps_json(obj) -> str:
    return json.dumps(_jsonable(obj), indent=2, sort_keys=True, allow_nan=False) + "\n"


def write_json(obj, path) -> Path:
    text = dumps_json(obj)
    return _atomic(path, lambda tmp: Path(tmp).write_text(text))


def write_text(text: str, path) -> Path:
    return _atomic(path, lambda tmp: Path(tmp).write_text(text))


def write_bytes(data: bytes, path) -> Path:
    return _atomic(path, lambda tmp: Path(tmp).write_bytes(data))


def write_npz(arrays: dict, path) -> Path:
    """An ``.npz`` that ``np.load(allow_pickle=False)`` reads, with fixed zip timestamps.

    ``np.savez`` stamps every member with the current time, so equal arrays would give
    different bytes; here members are written in sorted order with a constant date.
    """

    def _w(tmp):
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_STORED) as zf:
            for name in sorted(arrays):
                info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
                buf = io_module.BytesIO()
                np.lib.format.write_array(buf, np.asarray(arrays[name]), allow_pickle=False)
                zf.writestr(info, buf.getvalue())

    return _atomic(path, _w)


def _bytes(path: Path, stage: str) -> bytes:
    path = Path(path)
    if not path.is_file():
        raise MissingArtifactError(path, stage)
    try:
        return path.read_bytes()
    except OSError as exc:
        raise MissingArtifactError(path, stage, f"unreadable ({exc.strerror})") from None


def parse_npz(data: bytes, path, stage: str) -> dict:
    """The arrays of an ``.npz`` given as bytes (``path`` names it in errors); pickles refused."""
    try:
        with np.load(io_module.BytesIO(data), allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except Exception as exc:  # noqa: BLE001 - any unreadable file gets the same clear line
        raise MissingArtifactError(path, stage, f"unreadable ({type(exc).__name__})") from None


def parse_json(data: bytes, path, stage: str) -> dict:
    """A JSON object given as bytes; anything else (invalid, another type, too deep) is one line."""
    try:
        obj = json.loads(data)
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError):
        raise MissingArtifactError(path, stage, "not valid JSON") from None
    if not isinstance(obj, dict):
        raise MissingArtifactError(path, stage, f"a JSON {type(obj).__name__}, expected an object")
    return obj


def read_json(path, stage: str) -> dict:
    return parse_json(_bytes(path, stage), path, stage)


def parse_parquet(data: bytes, path, stage: str, columns: dict[str, str] | None = None) -> pd.DataFrame:
    """A Parquet table given as bytes, its schema checked; errors name the stage that makes it."""
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        df = pq.read_table(pa.BufferReader(data)).to_pandas()
    except Exception as exc:  # noqa: BLE001
        raise MissingArtifactError(path, stage, f"unreadable or truncated ({type(exc).__name__})") from None
    for col, kind in (columns or {}).items():
        if col not in df.columns:
            raise MissingArtifactError(path, stage, f"missing column '{col}'")
        ok = {
            "float": pd.api.types.is_float_dtype,
            "int": pd.api.types.is_integer_dtype,
            "str": lambda s: pd.api.types.is_string_dtype(s) or pd.api.types.is_object_dtype(s),
        }[kind](df[col])
        if not ok:
            raise MissingArtifactError(path, stage, f"of wrong type in column '{col}' (expected {kind})")
    return df


def read_parquet(path, stage: str, columns: dict[str, str] | None = None) -> pd.DataFrame:
    """Read a Parquet artifact and check its schema; errors name the stage that makes it."""
    return parse_parquet(_bytes(path, stage), path, stage, columns)


def file_sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def config_hash(obj) -> str:
    return hashlib.sha256(dumps_json(obj).encode()).hexdigest()
