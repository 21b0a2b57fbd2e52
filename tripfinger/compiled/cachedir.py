"""The per-user compile cache folder: where compiled model libraries, derivative sources and
the records of trusted model folders live. The cache is as trusted as the user's home: a
folder owned by someone else or writable by group or others is refused (exit 3, naming the
folder and the fix); an existing folder's mode is never changed; a new one is made 0700."""
from __future__ import annotations

import os
import stat
from pathlib import Path

from ..base.errors import CacheError


def cache_dir() -> Path:
    """Per-user cache folder: $TRIPFINGER_CACHE or $XDG_CACHE_HOME/tripfinger (read each
    call). Created 0700 if missing; an existing one must be this user's folder, not writable
    by group or others (CacheError otherwise; its mode is never changed)."""
    base = os.environ.get("TRIPFINGER_CACHE")
    if base:
        path, how = Path(base), "TRIPFINGER_CACHE"
    else:
        path = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "tripfinger"
        how = "TRIPFINGER_CACHE (or XDG_CACHE_HOME)"
    fix = f"set {how} to a folder of your own, or remove {str(path)!r}"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.mkdir(mode=0o700)
        os.chmod(path, 0o700)  # the folder just made, whatever the umask
    except FileExistsError:
        pass
    except OSError as exc:
        raise CacheError(f"compile cache {str(path)!r}: cannot be created ({exc.strerror or exc}); "
                         f"{fix}") from None
    check_trusted_dir(path, fix)
    return path


def check_trusted_dir(path: Path, fix: str) -> None:
    """A cache folder must be a real folder of this user, writable by nobody else."""
    try:
        st = os.lstat(path)
    except OSError as exc:
        raise CacheError(f"compile cache {str(path)!r}: {exc.strerror or exc}; {fix}") from None
    if stat.S_ISLNK(st.st_mode):
        st = os.stat(path)
    if not stat.S_ISDIR(st.st_mode):
        raise CacheError(f"compile cache {str(path)!r}: is not a folder; {fix}")
    if st.st_uid != os.getuid():
        raise CacheError(f"compile cache {str(path)!r}: owned by uid {st.st_uid}, not by you "
                         f"(uid {os.getuid()}); its libraries would run as you: {fix}")
    if st.st_mode & 0o022:
        raise CacheError(f"compile cache {str(path)!r}: writable by group or others (mode "
                         f"{stat.S_IMODE(st.st_mode):o}); its libraries would run as you: "
                         f"`chmod go-w {path}` or {fix}")
    if not os.access(path, os.W_OK | os.X_OK):
        raise CacheError(f"compile cache {str(path)!r}: not writable by you; {fix}")
