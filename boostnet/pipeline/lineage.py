"""Lineage: what a stage read, byte for byte, and what it wrote, recorded together or not at all.

A stage reads every input through :class:`Inputs` (a :class:`StageRun` is one): each file is read
once into memory, its hash is taken from those very bytes, checked against the producing stage's
``meta.json`` and recorded; the stage then parses the same bytes. So a file rewritten while the
stage runs is either caught or recorded as what was used, never vouched for unseen.

A producer's ``meta.json`` must be there and well formed (a missing or hand-edited one is an
error, not a pass: ``meta_sha256`` is the hash of its own content). It lists every output the stage
wrote; a file it does not list is not read. Artifacts made elsewhere enter through the explicit
import step, :func:`adopt` (``python -m boostnet.pipeline.lineage adopt <stage>``), which records them
as imported. Inputs must lie inside the data folder (no ``..``, no symlink out of it).

Config lineage: each meta records the config sections its stage reads (``config_read``); a stage
refuses an upstream artifact made with other values of the sections both read (worker counts and
progress bars aside: they change no result).

A stage writes its outputs into a private staging folder (``<data>/.staging/``);
:meth:`StageRun.commit` moves them into place under a lock, after removing the old ``meta.json``
and before writing the new one, and removes the outputs of the previous run that this one did not
make. A stage that fails, or is killed, before its commit leaves the folder as it was.

Measured times: ``timing.json`` files are written with the outputs but not hashed (no stage reads
them); in the other artifacts the documented timing fields (:data:`TIMING_KEYS`) are masked before
hashing, so ``meta.json`` is byte-identical between runs of one config, as the results are.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import io
import json
import os
import re
import shutil
import stat
import sys
import tempfile
from pathlib import Path

from boostnet import artifact_io
from boostnet.errors import ConfigError, MissingArtifactError
from boostnet.text import plural

from .config import experiment_config
from .graph import STAGES
from .paths import data_dir

VERSION = 2
META = "meta.json"
STAGING = ".staging"
LOCK = ".lineage.lock"
MAX_READ_BYTES = 4 << 30  # an input is read whole (hashed from the bytes used): 4 GiB at most
JOURNAL = ".commit.json"  # in a stage folder while its commit runs: what it may leave behind
# decision_time: the cost stage's C times per decision (cost/decision_cost.json)
TIMING_KEYS = frozenset({"fit_time_s", "wall_time_s", "fit_time_s_total", "decision_time"})
UNVOUCHED = frozenset({"timing.json"})  # written with the outputs, read by no stage
NOT_RESULTS = frozenset({"n_jobs", "progress"})  # config leaves that change no artifact
_HEX = re.compile(r"[0-9a-f]{64}")
_PART = re.compile(r"[A-Za-z0-9_.+=-]+")


# ---------------------------------------------------------------------------------------------
# hashes
# ---------------------------------------------------------------------------------------------
def _strip_timing(obj):
    if isinstance(obj, dict):
        return {k: _strip_timing(v) for k, v in obj.items() if k not in TIMING_KEYS}
    if isinstance(obj, list):
        return [_strip_timing(v) for v in obj]
    return obj


def _has_timing(obj) -> bool:
    if isinstance(obj, dict):
        return any(k in TIMING_KEYS or _has_timing(v) for k, v in obj.items())
    return isinstance(obj, list) and any(_has_timing(v) for v in obj)


def content_sha256(name: str, data: bytes) -> str:
    """The lineage hash of an artifact: sha256 of its bytes, with documented timing fields masked.

    A ``.json`` or ``.parquet`` that carries a field of :data:`TIMING_KEYS` is hashed as its content
    without those fields (canonical JSON; the Parquet table re-encoded without those columns), so a
    re-run that only measured other times gives the same hash, and any other edit changes it.
    """
    if name.endswith(".json"):
        try:
            obj = json.loads(data)
        except (ValueError, UnicodeDecodeError):
            obj = None
        if _has_timing(obj):
            data = b"json-without-timing\n" + artifact_io.dumps_json(_strip_timing(obj)).encode()
    elif name.endswith(".parquet"):
        import pyarrow as pa
        import pyarrow.parquet as pq

        try:
            cols = [c for c in pq.read_schema(pa.BufferReader(data)).names if c in TIMING_KEYS]
        except Exception:  # noqa: BLE001 - an unreadable file is hashed as bytes; its reader refuses it
            cols = []
        if cols:
            table = pq.read_table(pa.BufferReader(data)).drop_columns(cols)
            sink = io.BytesIO()
            pq.write_table(table, sink, compression="zstd")
            data = b"parquet-without-timing\n" + sink.getvalue()
    return hashlib.sha256(data).hexdigest()


def meta_digest(meta: dict) -> str:
    """The hash a ``meta.json`` carries of its own content (``meta_sha256`` left out)."""
    body = {k: v for k, v in meta.items() if k != "meta_sha256"}
    return hashlib.sha256(artifact_io.dumps_json(body).encode()).hexdigest()


def safe_rel(rel) -> bool:
    """A relative POSIX path inside the data folder: no absolute path, ``..``, backslash or odd byte."""
    if not isinstance(rel, str) or not rel or rel.startswith("/") or len(rel) > 1000:
        return False
    parts = rel.split("/")
    return all(_PART.fullmatch(p) and p not in (".", "..") for p in parts)


def check_meta(meta, path: Path, producer: str) -> dict:
    """A producer's ``meta.json`` as read, checked for shape; anything else is one clear line."""

    def bad(why):
        return MissingArtifactError(path, producer, f"malformed ({why})")

    if not isinstance(meta, dict):
        raise bad(f"a JSON {type(meta).__name__}, expected an object")
    if meta.get("stage") != producer:
        raise bad(f"'stage' is {meta.get('stage')!r}, expected {producer!r}")
    if meta.get("lineage_version") != VERSION:
        raise bad(f"lineage_version {meta.get('lineage_version')!r}, this code reads {VERSION}")
    if meta.get("meta_sha256") != meta_digest(meta):
        raise bad("its content does not match its meta_sha256: edited by hand?")
    for field in ("inputs", "outputs"):
        d = meta.get(field)
        if not isinstance(d, dict):
            raise bad(f"'{field}' is not an object")
        for rel, sha in d.items():
            if not safe_rel(rel):
                raise bad(f"'{field}' names {rel!r}: not a path inside the data folder")
            if not (isinstance(sha, str) and _HEX.fullmatch(sha)):
                raise bad(f"'{field}' has no sha256 for {rel!r}")
    if not all(rel.startswith(f"{producer}/") for rel in meta["outputs"]):
        raise bad(f"'outputs' names a file outside {producer}/")
    if not isinstance(meta.get("upstream"), dict) or not all(
        u in STAGES and isinstance(s, str) and _HEX.fullmatch(s) for u, s in meta["upstream"].items()
    ):
        raise bad("'upstream' is not an object of stage -> sha256")
    if meta.get("config_read") is not None and not isinstance(meta["config_read"], dict):
        raise bad("'config_read' is not an object")
    return meta


# ---------------------------------------------------------------------------------------------
# locking
# ---------------------------------------------------------------------------------------------
@contextlib.contextmanager
def _locked(root: Path, exclusive: bool):
    """Commits take the data folder's lock exclusively, reads of a producer's files shared, so a
    reader never sees half a commit. Only a commit creates the lock file (a read writes nothing);
    where there is none, no commit has happened that a read could overlap."""
    try:
        fd = os.open(root / LOCK, os.O_RDWR | (os.O_CREAT if exclusive else 0), 0o666)
    except OSError:
        if exclusive:  # a commit never goes unlocked (the lock path is a folder, unwritable, ...)
            raise
        yield
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH)
        yield
    finally:
        os.close(fd)  # releases the lock


def _diffs(a, b, prefix: str):
    """Each config leaf (dotted key, a, b) where ``a`` and ``b`` differ, results-relevant only, in
    sorted key order."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in NOT_RESULTS:
                yield from _diffs(a.get(k), b.get(k), f"{prefix}.{k}")
    elif a != b:
        yield (prefix, a, b)


def override_value(v) -> str:
    """``v`` as a Hydra override value (``[a,b]``, ``null``, ``true``), so a suggestion can be pasted."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ",".join(override_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ",".join(f"{k}:{override_value(x)}" for k, x in sorted(v.items())) + "}"
    if isinstance(v, str) and not re.fullmatch(r"[A-Za-z0-9_.+\-/]+", v):
        return json.dumps(v)
    return str(v)


def short_value(v) -> str:
    s = override_value(v)
    return s if len(s) <= 60 else s[:57] + "..."


# ---------------------------------------------------------------------------------------------
# reading
# ---------------------------------------------------------------------------------------------
class Inputs:
    """Reads a data folder's artifacts through lineage; ``read`` records each file's hash.

    ``consumer``/``config``: the reading stage and the config sections it reads (checked against
    each producer's ``config_read``); None for a reader outside the pipeline (no config check).
    """

    def __init__(self, root, consumer: str | None = None, config: dict | None = None):
        self.root = Path(root)
        self.consumer, self.config = consumer, config
        self.read_hashes: dict[str, str] = {}
        self.metas: dict[str, dict] = {}

    # -- paths ---------------------------------------------------------------------------------
    def path(self, rel: str, producer: str) -> Path:
        """``root/rel``, refused unless it resolves inside the data folder."""
        p = self.root / rel
        if not safe_rel(rel):
            raise MissingArtifactError(
                p,
                producer,
                "not a plain path inside the data folder (no '..'; names of letters, digits, '_.+=-')",
            )
        try:
            real = Path(os.path.realpath(p, strict=True))
            root = Path(os.path.realpath(self.root, strict=True))
        except FileNotFoundError:
            raise MissingArtifactError(p, producer) from None
        except (OSError, RuntimeError) as exc:  # a symlink loop, a permission error
            raise MissingArtifactError(p, producer, f"unreadable ({exc.__class__.__name__})") from None
        if root != real and root not in real.parents:
            raise MissingArtifactError(p, producer, f"a link out of the data folder (to {real})")
        return p

    def _bytes(self, rel: str, producer: str) -> bytes:
        p = self.path(rel, producer)
        if not p.is_file():
            raise MissingArtifactError(p, producer)
        if p.stat().st_size > MAX_READ_BYTES:
            raise MissingArtifactError(
                p, producer, f"larger than {MAX_READ_BYTES} bytes (what one read may hold)"
            )
        try:
            return p.read_bytes()
        except OSError as exc:
            raise MissingArtifactError(p, producer, f"unreadable ({exc.strerror})") from None

    # -- producers -----------------------------------------------------------------------------
    def meta(self, producer: str) -> dict:
        """The producer's ``meta.json``, checked (shape, self-hash, staleness, config); read once."""
        if producer in self.metas:
            return self.metas[producer]
        rel = f"{producer}/{META}"
        mpath = self.root / rel
        with _locked(self.root, exclusive=False):
            if not (self.root / producer).exists():
                raise MissingArtifactError(self.root / producer, producer)
            if not mpath.is_file():
                if os.path.lexists(self.root / producer / JOURNAL):
                    raise MissingArtifactError(
                        mpath,
                        producer,
                        f"missing: a commit of '{producer}' was killed midway ({JOURNAL} is left), so "
                        f"nothing vouches for the torn folder; re-run '{producer}' (adopt refuses it)",
                    )
                raise MissingArtifactError(
                    mpath,
                    producer,
                    "missing, so nothing vouches for the files beside it (re-run that stage, or "
                    f"record files made elsewhere: python -m boostnet.pipeline.lineage adopt {producer})",
                )
            data = self._bytes(rel, producer)
            try:
                meta = json.loads(data)
            except (ValueError, UnicodeDecodeError, RecursionError):
                raise MissingArtifactError(mpath, producer, "not valid JSON") from None
            check_meta(meta, mpath, producer)
            self._check_current(producer, meta)
        self._check_config(producer, meta)
        self.metas[producer] = meta
        return meta

    def _check_current(self, producer: str, meta: dict) -> None:
        """Stale: a file the producer read has changed since it ran. One that is gone cannot be
        compared (a data folder that holds only some stages); the producer's own files still are."""
        for rel, sha in meta["inputs"].items():
            up = rel.split("/", 1)[0]
            current = self.read_hashes.get(rel)  # a file this reader has read: its hash is known
            if current is None:
                p = self.root / rel
                if not safe_rel(rel) or not os.path.lexists(p):
                    continue
                bad = linked_part(self.root, rel)
                if bad is not None or not p.is_file():
                    raise MissingArtifactError(
                        p, up, "a link or not a regular file (a stage's inputs are plain files)"
                    )
                if p.stat().st_size > MAX_READ_BYTES:
                    raise MissingArtifactError(
                        p, up, f"larger than {MAX_READ_BYTES} bytes (what one read may hold)"
                    )
                try:
                    current = content_sha256(rel, p.read_bytes())
                except (OSError, MemoryError) as exc:
                    raise MissingArtifactError(p, up, f"unreadable ({type(exc).__name__})") from None
            if current != sha:
                raise MissingArtifactError(
                    self.root / producer,
                    producer,
                    f"stale ({rel} changed after '{producer}' ran; '{up}' re-ran?)",
                )

    def _check_config(self, producer: str, meta: dict) -> None:
        made = meta.get("config_read")
        if self.config is None or made is None:
            return  # a reader outside the pipeline, or adopted files: nothing recorded to compare
        d = config_difference(producer, made, self.config)
        if d:
            k, was, now = d
            key = k.split(".", 1)[0]
            raise MissingArtifactError(
                self.root / producer,
                producer,
                f"made with {k}={short_value(was)}, but this run of '{self.consumer}' has "
                f"{k}={short_value(now)} (both stages read '{key}'): re-run '{producer}' with this "
                f"config, or pass {k}={short_value(was)}",
            )

    def has(self, rel: str, producer: str) -> bool:
        """Whether ``producer``'s last run wrote ``rel`` (an optional output)."""
        return rel in self.meta(producer)["outputs"]

    def read(self, rel: str, producer: str) -> bytes:
        """``rel``'s bytes, as ``producer`` recorded them; the hash of these bytes is recorded."""
        meta = self.meta(producer)
        if rel not in meta["outputs"]:
            raise MissingArtifactError(
                self.root / rel, producer, f"not among the outputs its meta.json records ({producer}/{META})"
            )
        with _locked(self.root, exclusive=False):
            data = self._bytes(rel, producer)
        sha = content_sha256(rel, data)
        if sha != meta["outputs"][rel]:
            raise MissingArtifactError(
                self.root / rel,
                producer,
                f"modified since the '{producer}' stage wrote it (edited, or rewritten by another run)",
            )
        self.read_hashes[rel] = sha
        return data

    # -- parsed reads --------------------------------------------------------------------------
    def json(self, rel: str, producer: str) -> dict:
        return artifact_io.parse_json(self.read(rel, producer), self.root / rel, producer)

    def parquet(self, rel: str, producer: str, columns: dict | None = None):
        return artifact_io.parse_parquet(self.read(rel, producer), self.root / rel, producer, columns)

    def network(self, folder: str, producer: str):
        """(arrays, model metadata) of the network in ``folder`` (boostnet.network format)."""
        from boostnet import network

        return network.parse_network(
            self.read(f"{folder}/{network.WEIGHTS_FILE}", producer),
            self.read(f"{folder}/{network.MODEL_FILE}", producer),
            self.root / folder,
            producer,
        )


# ---------------------------------------------------------------------------------------------
# a stage's run: inputs, staged outputs, the commit
# ---------------------------------------------------------------------------------------------
def check_stage_folder(key: str, root, name: str) -> None:
    """``root/name`` must be absent or a folder inside ``root`` (both resolved): a link out of it,
    a loop or a file there would make a commit write elsewhere. One ConfigError line otherwise."""
    root = Path(root)
    dest = root / name
    if not os.path.lexists(dest):
        return
    try:
        real = Path(os.path.realpath(dest, strict=True))
        base = Path(os.path.realpath(root, strict=True))
    except (OSError, RuntimeError) as exc:
        raise ConfigError(
            key, str(dest), f"a stage folder that can be resolved ({exc.__class__.__name__})"
        ) from None
    if base not in real.parents or not real.is_dir():
        raise ConfigError(key, str(dest), f"a stage folder inside {root} (this one leads to {real})")


def linked_part(root, rel: str) -> Path | None:
    """The first component of ``root/rel`` below ``root`` that is a symbolic link (or not a folder
    where a folder must be), or None. ``root`` itself may be reached through a link; nothing below."""
    p = Path(root)
    parts = rel.split("/")
    for i, part in enumerate(parts):
        p = p / part
        try:
            st = os.lstat(p)
        except FileNotFoundError:
            return None
        except OSError:
            return p
        if stat.S_ISLNK(st.st_mode) or (i < len(parts) - 1 and not stat.S_ISDIR(st.st_mode)):
            return p
    return None


def check_no_links(key: str, root, stage: str) -> None:
    """A stage folder holds no symbolic link at any depth (a commit would write or delete through
    it, out of the data folder). One ConfigError line otherwise; before any work."""
    top = Path(root) / stage
    if not top.is_dir() or top.is_symlink():
        return
    for dirpath, dirnames, filenames in os.walk(top):  # os.walk never follows links
        for n in dirnames + filenames:
            q = Path(dirpath) / n
            if q.is_symlink():
                raise ConfigError(
                    key, str(q), f"a stage folder without links (this one leads to {os.path.realpath(q)})"
                )


def destination(path) -> str:
    """A path a stage wrote under ``<data>/.staging/<stage>.<pid>.<tag>/``, as the path it commits to."""
    return re.sub(rf"/{re.escape(STAGING)}/[^/]+/", "/", str(path))


def stage_config(cfg, stage: str) -> dict:
    """The config ``stage``'s outputs depend on: its sections, and of a section named only by some
    of its keys (``evaluate.band``) just those keys."""
    exp = experiment_config(cfg)
    out: dict = {}
    for k in STAGES[stage].keys:
        section, _, leaf = k.partition(".")
        if not leaf:
            out[section] = exp.get(section)
        else:
            src = exp.get(section)
            out.setdefault(section, {})[leaf] = src.get(leaf) if isinstance(src, dict) else None
    return out


def depends_on(producer: str) -> dict[str, set | None]:
    """{section: None (all of it) or the set of its keys} that ``producer``'s outputs depend on."""
    out: dict[str, set | None] = {}
    for k in STAGES[producer].keys if producer in STAGES else ():
        section, _, leaf = k.partition(".")
        if not leaf:
            out[section] = None
        elif out.get(section, set()) is not None:
            out.setdefault(section, set()).add(leaf)
    return out


def config_difference(producer: str, made: dict, now: dict):
    """The first (key, made, now) where a config ``producer`` was made with and the current one differ,
    in what the producer's outputs depend on (key by key: a section it reads in part is compared
    only in those keys, also in a meta recorded whole by an older version), else None."""
    return next(_config_differences(producer, made, now), None)


def config_differences(producer: str, made: dict, now: dict) -> list[tuple[str, object, object]]:
    """Every (key, made, now) where they differ, as :func:`config_difference` compares them."""
    return list(_config_differences(producer, made, now))


def _config_differences(producer: str, made: dict, now: dict):
    deps = depends_on(producer)
    for key in sorted(set(made) & set(now)):
        a, b = made[key], now[key]
        leaves = deps.get(key)
        if leaves is not None:
            # the leaves both stages read (a consumer reading part of the section records just its
            # leaves); an absent section counts as one whose leaves are all absent
            common = set(leaves)
            for side in (a, b):
                if isinstance(side, dict):
                    common &= set(side)
            a = {k: (a.get(k) if isinstance(a, dict) else None) for k in sorted(common)}
            b = {k: (b.get(k) if isinstance(b, dict) else None) for k in sorted(common)}
        yield from _diffs(a, b, key)


class StageRun(Inputs):
    """One run of ``stage``, in one form in every stage body: ``stage = StageRun(cfg, "split")``
    before any work (it checks the data folder), read with ``stage.parquet(...)`` and the like,
    then ``with stage:`` around every write under ``stage.out()`` (a staging folder) and the
    closing ``stage.commit(meta)``: leaving the block without a commit discards the staging.
    tests/test_pipeline_layer.py keeps the bodies to this form."""

    def __init__(self, cfg, stage: str):
        super().__init__(data_dir(cfg), stage, stage_config(cfg, stage))
        self.stage = stage
        check_stage_folder("paths.data_dir", self.root, stage)  # before any work
        check_no_links("paths.data_dir", self.root, stage)
        self.config_sha256 = artifact_io.config_hash(experiment_config(cfg))
        self._staging: Path | None = None
        self.committed = False

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        self.discard()
        return False

    def out(self, sub: str = "") -> Path:
        """Where the stage writes ``<stage>/<sub>`` until its commit (created on first use)."""
        if self._staging is None:
            base = self.root / STAGING
            base.mkdir(parents=True, exist_ok=True)
            if base.is_symlink() or not base.is_dir():
                raise ConfigError(
                    "paths.data_dir", str(base), "a data folder whose .staging is a plain folder (not a link)"
                )
            for old in base.glob(f"{self.stage}.*"):  # left by killed runs of this stage
                pid = old.name.split(".")[1]
                if pid.isdigit() and not artifact_io.pid_alive(int(pid)):
                    shutil.rmtree(old, ignore_errors=True)
            self._staging = Path(tempfile.mkdtemp(dir=base, prefix=f"{self.stage}.{os.getpid()}."))
        d = self._staging / self.stage / sub
        d.mkdir(parents=True, exist_ok=True)
        return d

    def discard(self) -> None:
        if self._staging is not None:
            shutil.rmtree(self._staging, ignore_errors=True)
            self._staging = None

    def commit(self, meta: dict | None = None) -> dict:
        """Record the lineage in ``<stage>/meta.json`` and move every staged file into place."""
        staged = self.out()
        files = sorted(p for p in staged.rglob("*") if p.is_file() and not p.name.startswith("."))
        rels = {f"{self.stage}/{p.relative_to(staged).as_posix()}": p for p in files}
        if f"{self.stage}/{META}" in rels:
            raise RuntimeError(f"{self.stage}: write meta.json through commit(), not directly")
        outputs = {
            r: content_sha256(r, p.read_bytes()) for r, p in rels.items() if Path(r).name not in UNVOUCHED
        }
        record = dict(meta or {})
        record.update(
            stage=self.stage,
            lineage_version=VERSION,
            config_read=self.config,
            config_sha256=self.config_sha256,
            inputs=dict(sorted(self.read_hashes.items())),
            upstream={u: m["meta_sha256"] for u, m in sorted(self.metas.items())},
            outputs=outputs,
            unvouched=sorted(r for r in rels if Path(r).name in UNVOUCHED),
        )
        record["meta_sha256"] = meta_digest(record)
        artifact_io.write_json(record, staged / META)
        dest = self.root / self.stage
        with _locked(self.root, exclusive=True):
            old, journal = dest / META, dest / JOURNAL
            previous: list[str] = []
            for f in (old, journal):  # the last run's outputs; a journal: a commit killed midway
                if f.is_file():
                    with contextlib.suppress(
                        ValueError, OSError, UnicodeDecodeError, AttributeError, TypeError
                    ):
                        o = json.loads(f.read_bytes())
                        previous += [
                            r for r in [*o.get("outputs", {}), *o.get("unvouched", [])] if safe_rel(r)
                        ]
            # every path it moves to or removes resolved against the data folder: no link at any depth
            previous = [r for r in previous if r.startswith(f"{self.stage}/")]
            for r in sorted(set(previous) | set(rels) | {f"{self.stage}/{JOURNAL}", f"{self.stage}/{META}"}):
                bad = linked_part(self.root, r)
                if bad is not None:
                    raise ConfigError(
                        "paths.data_dir",
                        str(bad),
                        f"a stage folder without links (a commit of '{self.stage}' would write or "
                        f"delete through this one, to {os.path.realpath(bad)})",
                    )
            dest.mkdir(parents=True, exist_ok=True)
            artifact_io.write_json({"outputs": sorted(set(previous) | set(rels))}, journal)
            if old.is_file():
                old.unlink()  # from here until the new one is in place nothing vouches for the folder
            for r, p in rels.items():
                target = self.root / r
                target.parent.mkdir(parents=True, exist_ok=True)
                os.replace(p, target)
            for r in previous:  # the previous run's outputs that this one did not make
                if r not in rels and r.startswith(f"{self.stage}/"):
                    with contextlib.suppress(FileNotFoundError, IsADirectoryError):
                        (self.root / r).unlink()
            os.replace(staged / META, dest / META)
            journal.unlink()
        self.discard()
        self.committed = True
        return record


# ---------------------------------------------------------------------------------------------
# the import step
# ---------------------------------------------------------------------------------------------
def adopt(root, stage: str, source: str = "", extra: dict | None = None) -> dict:
    """Record the files already in ``root/<stage>/`` as that stage's outputs, marked imported.

    For artifacts made elsewhere (another machine, an older version): their ``meta.json`` says
    ``imported`` and records no inputs and no config, so nothing upstream vouches for them.
    ``extra``: descriptive fields to keep in the record (e.g. an old meta.json's row counts).
    """
    root = Path(root)
    if stage not in STAGES:
        raise MissingArtifactError(root / stage, stage, f"not a stage (one of {sorted(STAGES)})")
    folder = root / stage
    if not folder.is_dir():
        raise MissingArtifactError(folder, stage)
    real_root = Path(os.path.realpath(root))
    if folder.is_symlink() or real_root not in Path(os.path.realpath(folder)).parents:
        raise MissingArtifactError(folder, stage, "a link out of the data folder: adopt a copy")
    _whole_folder(root, stage)
    reader = Inputs(root)
    rels = []
    for p in sorted(folder.rglob("*")):
        rel = p.relative_to(root).as_posix()
        if p.name == META or any(s.startswith(".") for s in rel.split("/")):
            continue
        if p.is_symlink() or not (p.is_file() or p.is_dir()):  # links, loops, fifos: not artifacts
            raise MissingArtifactError(p, stage, "not a regular file (adopt records copies, not links)")
        if p.is_file():
            reader.path(rel, stage)  # inside the data folder, plain names
            if p.stat().st_size > MAX_READ_BYTES:
                raise MissingArtifactError(
                    p, stage, f"larger than {MAX_READ_BYTES} bytes (what one read may hold)"
                )
            rels.append(rel)
    record = dict(extra or {})
    record.update(
        {
            "stage": stage,
            "lineage_version": VERSION,
            "imported": True,
            "source": source,
            "config_read": None,
            "inputs": {},
            "upstream": {},
            "outputs": {
                r: content_sha256(r, (root / r).read_bytes()) for r in rels if Path(r).name not in UNVOUCHED
            },
            "unvouched": [r for r in rels if Path(r).name in UNVOUCHED],
        }
    )
    record["meta_sha256"] = meta_digest(record)
    with _locked(root, exclusive=True):
        _whole_folder(root, stage)  # again under the lock: no commit began meanwhile
        artifact_io.write_json(record, folder / META)
    return record


def _whole_folder(root: Path, stage: str) -> None:
    """Adopt records only a whole folder: none with a journal (a commit killed midway: some files
    of the new run moved in, some of the old left) and none with a staging folder of that stage
    (a run in progress, or one killed that the next run of the stage cleans up)."""
    if os.path.lexists(root / stage / JOURNAL):
        raise MissingArtifactError(
            root / stage,
            stage,
            f"torn: a commit of '{stage}' was killed midway ({JOURNAL} is left); re-run '{stage}', "
            "adopt records only whole folders",
        )
    staging = root / STAGING
    left = sorted(p.name for p in staging.glob(f"{stage}.*")) if staging.is_dir() else []
    if left:
        raise MissingArtifactError(
            root / stage,
            stage,
            f"not whole: a run of '{stage}' is in progress or was killed ({STAGING}/{left[0]} is left); "
            f"re-run '{stage}' (or wait for it), adopt records only whole folders",
        )


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(
        prog="python -m boostnet.pipeline.lineage",
        description="adopt: record the files in <data-dir>/<stage>/ as that stage's outputs (imported).",
    )
    sub = ap.add_subparsers(dest="cmd", required=True)
    a = sub.add_parser("adopt", help="record artifacts made elsewhere")
    a.add_argument("stage", help=f"one of {sorted(STAGES)}")
    a.add_argument("--data-dir", default="data")
    a.add_argument("--source", default="", help="where they came from (recorded)")
    args = ap.parse_args(argv)
    try:
        rec = adopt(Path(args.data_dir), args.stage, args.source)
    except MissingArtifactError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a folder that cannot be read or written
        print(
            f"error: {exc.filename}: {exc.strerror}: expected a readable stage folder in a writable data folder",
            file=sys.stderr,
        )
        return 2
    print(
        f"adopted {plural(len(rec['outputs']), 'file')} as '{args.stage}' outputs -> {Path(args.data_dir) / args.stage / META}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
