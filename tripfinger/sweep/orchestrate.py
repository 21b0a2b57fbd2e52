"""Running a sweep on Dask: the output folder, Parquet part files, resume, the final table."""
from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..base.errors import ConfigError, EnvironmentFailure, Interrupted
from ..compiled.model import load
from ..base.phases import pause_point
from ..storage.outfolder import SWEEP_FORMAT, check_out_path, check_replaceable
from ..storage.resultdir import building, locked
from ..storage.results import atomic_write, atomic_write_text, check_writable, read_json, versions
from .design import RETRIES
from .maps import write_maps
from .runs import frame, run_batch
from .spec import MANIFEST, MAX_PART_BYTES, PARTS, SUMMARY, Sweep, TABLE, _json_default
from .stats import summarise


# ---------------------------------------------------------------------------------------------


@dataclass
class Outcome:
    out: Path
    table: Any
    summary: dict
    files: list[Path]
    resumed: int = 0   # runs found done in the part files when the sweep started


def check_out(out: Path, sw: Sweep, resume: bool, overwrite: bool) -> int:
    """Refuse an output folder before anything is written; returns the number of runs done
    (with --resume). --overwrite replaces only a folder tripfinger wrote."""
    check_out_path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {str(out)!r}: is a file, not a folder")
    if not out.exists() or not any(out.iterdir()):
        check_writable(out)
        return 0
    man = out / MANIFEST
    if resume:
        if not man.is_file():
            raise ConfigError(f"--out {str(out)!r}: no {MANIFEST} here, nothing to resume")
        old = read_json(man)
        if not isinstance(old, dict) or "digest" not in old:
            raise ConfigError(f"{str(man)!r}: not a tripfinger sweep manifest (no digest)")
        if old.get("digest") != sw.digest():
            raise ConfigError(f"--out {str(out)!r}: holds a different sweep (its runs, base or "
                              "model differ); use another --out, or --overwrite")
        return len(_done_ids(out))
    if overwrite:
        check_replaceable(out, overwrite=True)
        return 0
    raise ConfigError(f"--out {str(out)!r}: exists and is not empty; use --resume to continue "
                      "the sweep in it, --overwrite to replace it, or another --out")


def _part_files(out: Path) -> list[Path]:
    return sorted((out / PARTS).glob("part-*.parquet"))


def _read_part(path: Path, columns: list[str] | None = None) -> Any:
    """A part file as a pyarrow Table; a corrupt one is a ConfigError naming it."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    if path.stat().st_size > MAX_PART_BYTES:
        raise ConfigError(f"part file {str(path)!r}: larger than {MAX_PART_BYTES >> 20} MiB; not "
                          "one of this sweep's parts")
    try:
        return pq.read_table(path, columns=columns)
    except (OSError, ValueError, KeyError, pa.ArrowException) as exc:
        why = " ".join(str(exc).split())[:200]
        raise ConfigError(f"part file {str(path)!r}: unreadable ({why}); delete it and "
                          "--resume to run its runs again") from None


def _done_ids(out: Path) -> set[int]:
    done: set[int] = set()
    for p in _part_files(out):
        ids = _read_part(p, ["run"]).column("run").to_pylist()
        if not all(isinstance(i, int) for i in ids):
            raise ConfigError(f"part file {str(p)!r}: its run column is not integers")
        done.update(ids)
    return done


def _write_part(out: Path, df: Any) -> Path:
    ids = df["run"].tolist()
    tag = hashlib.sha256(json.dumps(ids).encode()).hexdigest()[:10]
    path = out / PARTS / f"part-{min(ids):06d}-{max(ids):06d}-{tag}.parquet"
    return atomic_write(path, lambda tmp: df.to_parquet(tmp, index=False))


def assemble(out: Path, sw: Sweep) -> Any:
    """The final table from the part files: one row per run, ordered by run number."""
    import pandas as pd
    parts = [_read_part(p).to_pandas() for p in _part_files(out)]
    df = pd.concat(parts, ignore_index=True) if parts else frame([], [a.name for a in sw.axes], sw.fingers)
    dup = df["run"][df["run"].duplicated()].tolist()
    if dup:  # cannot happen by construction; never hand back a table with doubled runs
        raise ConfigError(f"{out / PARTS}: runs {dup[:5]} appear in more than one part file")
    missing = sorted(set(range(sw.n)) - set(df["run"]))
    if missing:
        raise ConfigError(f"{out / PARTS}: runs {missing[:5]} are missing")
    extra = sorted(set(df["run"]) - set(range(sw.n)))
    if extra or list(df.columns) != list(frame([], [a.name for a in sw.axes], sw.fingers).columns):
        raise ConfigError(f"{out / PARTS}: part files that do not belong to this sweep (runs "
                          f"{extra[:5]} or other columns); use --overwrite")
    return df.sort_values("run", kind="stable").reset_index(drop=True)


def batches(ids: list[int], size: int) -> list[list[int]]:
    return [ids[i:i + size] for i in range(0, len(ids), size)]


def _batch_size(sw: Sweep, n_todo: int, workers: int) -> int:
    if sw.batch_size:
        return sw.batch_size
    return max(1, min(16, math.ceil(n_todo / (4 * max(1, workers)))))


def check_scheduler(address: str) -> None:
    """Refuse a malformed --scheduler address (ConfigError) before anything is written."""
    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port
    try:
        scheme, loc = parse_address(address, strict=True)
        if scheme in ("tcp", "tls"):
            host, port = parse_host_port(loc)
            if not host or not 0 < int(port) < 65536:
                raise ValueError("host and port 1-65535 needed")
        elif scheme not in ("inproc", "ucx", "ws", "wss"):
            raise ValueError(f"unknown protocol {scheme!r}")
    except (ValueError, TypeError) as exc:
        raise ConfigError(f"--scheduler {address!r}: not a scheduler address ({exc}); write "
                          "e.g. tcp://host:8786") from None


def _client(scheduler: str | None, workers: int | None) -> tuple[Any, Any]:
    import logging
    from distributed import Client, LocalCluster
    if scheduler:
        check_scheduler(scheduler)
        try:
            return Client(scheduler, timeout="20s"), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise EnvironmentFailure(f"--scheduler {scheduler!r}: cannot connect "
                                     f"({' '.join(str(exc).split())[:200]}); nothing "
                                     "written") from None
    n = workers or os.cpu_count() or 1
    # CRITICAL: a Ctrl-C reaches the workers too, and their nannies log the shutdown as errors
    # dashboard on a free port (":0"): None still means 8787, and a busy 8787 warns
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           dashboard_address=":0", silence_logs=logging.CRITICAL)
    return Client(cluster), cluster


def run(sw: Sweep, out: str | Path, *, client: Any = None, scheduler: str | None = None,
        workers: int | None = None, resume: bool = False, overwrite: bool = False,
        progress: bool = True, maps: bool = True,
        on_part: Callable[[Any, Path], None] | None = None, figures: Any = None) -> Outcome:
    """Run the sweep on Dask (a LocalCluster of `workers` processes, an existing `client`, or
    the cluster at `scheduler`), streaming each finished batch to OUT/parts; then assemble
    OUT/runs.parquet, OUT/summary.json and the maps. `on_part(client, path)` is called after
    each part is written (tests use it to kill a worker). `figures` (a figures.FigureOutput):
    the maps' format and resolution.

    Under OUT's lock (`resultdir.locked`). A new sweep, or a resumed one, writes its parts
    into OUT itself (the parts folder is the resumable unit); --overwrite builds the new
    sweep beside OUT and renames it into place at the end, so the old one stays whole until
    the new one is complete (an interrupted overwrite keeps the old sweep)."""
    out = Path(out)
    check_out(out, sw, resume, overwrite)  # before the lock: nothing written on bad input
    with locked(out):
        done_before = check_out(out, sw, resume, overwrite)
        replacing = overwrite and not resume and out.is_dir() and any(out.iterdir())
        if not replacing:
            return _run_in(sw, out, out, client, scheduler, workers, resume, progress, maps,
                           on_part, done_before, figures)
        try:
            with building(out) as staged:
                res = _run_in(sw, staged, out, client, scheduler, workers, False, progress,
                              maps, on_part, 0, figures)
        except Interrupted as exc:
            raise Interrupted(f"sweep interrupted; the old sweep in {out}/ is unchanged, the "
                              "new one is discarded (run it again with --overwrite)") from exc
    res.out = out
    res.files = [out / p.name for p in res.files]
    return res


def _run_in(sw: Sweep, work: Path, out: Path, client: Any, scheduler: str | None,
            workers: int | None, resume: bool, progress: bool, maps: bool,
            on_part: Callable[[Any, Path], None] | None, done_before: int,
            figures: Any) -> Outcome:
    """The sweep written into `work` (OUT itself, or its stage); `out` names it for users."""
    from tqdm import tqdm
    from distributed import as_completed
    done = _done_ids(work) if resume else set()
    todo = [i for i in range(sw.n) if i not in done]
    own = own_client = None
    if todo and client is None:  # connect before anything is written
        client, own = _client(scheduler, workers)
        own_client = client
    t0 = time.perf_counter()
    ctx = sw.context()
    axes = [a.name for a in sw.axes]
    bar = None
    try:
        (work / PARTS).mkdir(parents=True, exist_ok=True)
        atomic_write_text(work / MANIFEST, json.dumps({
            "format": SWEEP_FORMAT, "name": sw.name, "source": sw.source, "digest": sw.digest(),
            "runs": sw.n, "design": sw.design,
            "axes": [a.name for a in sw.axes], "base": sw.base_data, "threshold": sw.threshold,
            "t_end": sw.t_end, "points": sw.points, "overrides": sw.overrides, "notes": sw.notes,
            "versions": versions(load("three_finger").manifest)}, indent=1,
            default=_json_default))
        bar = tqdm(total=sw.n, initial=len(done), unit="run", desc=f"sweep {sw.name}",
                   file=sys.stderr, disable=not progress, dynamic_ncols=True)
        if todo:
            n_workers = max(1, len(client.scheduler_info().get("workers", {})) or 1)
            size = _batch_size(sw, len(todo), n_workers)
            digest = sw.digest()[:12]
            futures = [client.submit(run_batch, [(i, sw.points[i], sw.overrides[i]) for i in b],
                                     ctx, key=f"tripfinger-sweep-{digest}-{b[0]}-{b[-1]}",
                                     retries=RETRIES, pure=False)
                       for b in batches(todo, size)]
            for fut in as_completed(futures):
                try:
                    rows = fut.result()
                except Exception as exc:  # noqa: BLE001
                    n = len(_done_ids(work))
                    raise EnvironmentFailure(
                        f"a sweep task failed after {RETRIES} retries ({type(exc).__name__}: "
                        f"{' '.join(str(exc).split())[:300]}); {n} of {sw.n} runs are stored in "
                        f"{out / PARTS}, continue with --resume") from exc
                path = _write_part(work, frame(rows, axes, sw.fingers))
                bar.update(len(rows))
                pause_point("sweep.part")
                if on_part is not None:
                    on_part(client, path)
    except KeyboardInterrupt:
        n = len(_done_ids(work)) if (work / PARTS).is_dir() else 0
        raise Interrupted(f"sweep interrupted; {n} of {sw.n} runs are stored in {out / PARTS}, "
                          "each part complete; continue with --resume") from None
    finally:
        if bar is not None:
            bar.close()
        _close_quietly(own_client, own)
    wall = time.perf_counter() - t0
    table = assemble(work, sw)
    files = [atomic_write_bytes_parquet(work / TABLE, table)]
    map_files = write_maps(table, sw, work, figures=figures) if maps else []
    summ = summarise(table, sw)
    summ.update({"wall_time_s": round(wall, 2), "resumed_runs": done_before,
                 "maps": [p.name for p in map_files],
                 "versions": versions(load("three_finger").manifest)})
    files.append(atomic_write_text(work / SUMMARY, json.dumps(summ, indent=1,
                                                              default=_json_default)))
    return Outcome(out=work, table=table, summary=summ, files=files + map_files,
                   resumed=done_before)


def _close_quietly(client: Any, cluster: Any) -> None:
    """Close our own client and cluster; after Ctrl-C their shutdown must not print."""
    import contextlib
    import io
    import logging
    logging.getLogger("distributed").setLevel(logging.CRITICAL)
    with contextlib.redirect_stderr(io.StringIO()):
        for thing in (client, cluster):
            if thing is not None:
                try:
                    thing.close()
                except Exception:  # noqa: BLE001 - already shutting down after an error
                    pass


def atomic_write_bytes_parquet(path: Path, df: Any) -> Path:
    return atomic_write(path, lambda tmp: df.to_parquet(tmp, index=False))
