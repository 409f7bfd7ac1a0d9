"""Atomic file writes: write under a temporary name in the same folder, fsync, then rename.

Temporary names follow one pattern, ``.{final name}.{8 random characters}.tmp{suffix}`` (for
example ``.lidarcap_train.hdf5.k3x9q0ab.tmp`` or ``.last.pt.k3x9q0ab.tmp.pt``: a writer that
needs its file's extension, such as ``np.savez`` or ``savefig``, asks for it as ``suffix``), so
a leftover of a killed run is recognised anywhere by :func:`leftover_temporaries`.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
from pathlib import Path
from typing import Iterator

_SUFFIX = re.compile(r"(?:\.[A-Za-z0-9_-]+)*")
# what atomic_path writes; earlier versions wrote ".{name}.{8 chars}.tmp" (matched too) and, with
# a suffix, ".{name}.{8 chars}{suffix}" where the suffix repeated the name's extension (LEGACY)
TEMP_NAME = re.compile(r"\.(?P<final>.+)\.(?P<token>[a-z0-9_]{8})\.tmp(?P<suffix>" + _SUFFIX.pattern + r")")
LEGACY_TEMP_NAME = re.compile(r"\.(?P<final>.+(?P<ext>\.[A-Za-z0-9_-]+))\.[a-z0-9_]{8}(?P=ext)")


# a write that failed for lack of room or permission, or on a failing or read-only disk: the CLIs
# print these as one line naming the file, exit 2 (simlidar.cli.run_command)
WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.EROFS, errno.EACCES, errno.EPERM})


def _writing(e: OSError, final: Path, tmp: Path | None) -> bool:
    """Whether ``e`` is a failed write of ``final`` or its temporary file ``tmp``: one of
    ``WRITE_ERRNOS`` that names either (Python's errors) or, unnamed, mentions ``tmp`` or is a lack
    of room (h5py's errors)."""
    if e.errno not in WRITE_ERRNOS:
        return False
    if e.filename is not None:
        named = Path(e.filename)
        return named.parent == final.parent and (named.name == final.name or is_temporary(named.name))
    return (tmp is not None and tmp.name in str(e)) or e.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)


def _create_temp(final: Path, suffix: str) -> Path:
    """Create (exclusively, empty, with the permissions of an ordinary new file) a temporary file
    next to ``final``, named by the pattern above."""
    for _ in range(100):
        tmp = final.parent / f".{final.name}.{secrets.token_hex(4)}.tmp{suffix}"
        try:
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:
            continue
        return tmp
    raise FileExistsError(f"no free temporary name next to {final}")


@contextlib.contextmanager
def atomic_path(final: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path next to ``final``; on success it is fsynced and renamed to ``final``.

    The temporary name ends in ``.tmp`` followed by ``suffix`` when one is given (``".npz"``,
    ``".png"``: for writers that look at the extension). On any exception (KeyboardInterrupt
    included) the temporary file is removed, so nothing half-written ever appears under the final
    name; a kill (SIGKILL, power loss) may leave it, for :func:`leftover_temporaries` to remove.
    A write that fails (a full disk, a read-only folder: ``WRITE_ERRNOS``) is raised as an
    ``OSError`` of the same errno naming ``final``, not the temporary name.
    """
    final = Path(final)
    suffix = "" if suffix in (None, ".tmp") else suffix
    if not _SUFFIX.fullmatch(suffix):
        raise ValueError(f"atomic_path: suffix {suffix!r} is not an extension like '.npz'")
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp_path: Path | None = None
    try:
        tmp_path = _create_temp(final, suffix)
        yield tmp_path
        with open(tmp_path, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp_path, final)
        with contextlib.suppress(OSError):
            dfd = os.open(final.parent, os.O_RDONLY)
            os.fsync(dfd)
            os.close(dfd)
    except OSError as e:
        if _writing(e, final, tmp_path):
            raise OSError(e.errno, os.strerror(e.errno), str(final)) from e
        raise
    finally:
        if tmp_path is not None and tmp_path.exists():
            tmp_path.unlink()


def is_temporary(name: str) -> bool:
    """Whether a file name is one of :func:`atomic_path`'s temporary names."""
    return bool(TEMP_NAME.fullmatch(name) or LEGACY_TEMP_NAME.fullmatch(name))


def leftover_temporaries(folder: str | os.PathLike, remove: bool = False, recursive: bool = True) -> list[Path]:
    """The temporary files of :func:`atomic_path` under ``folder`` (in every sub-folder unless
    ``recursive`` is False; symbolic links to folders are not followed), sorted; with ``remove``
    they are deleted too. Only for folders no other process is writing into: a temporary name
    is a write in progress until its writer is gone."""
    folder = Path(folder)
    found: list[Path] = []
    for root, dirs, files in os.walk(folder):
        found += [Path(root) / f for f in files if is_temporary(f)]
        if not recursive:
            break
    found.sort()
    if remove:
        for p in found:
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
    return found


def write_bytes_atomic(final: str | os.PathLike, data: bytes) -> None:
    with atomic_path(final) as tmp:
        tmp.write_bytes(data)


def write_text_atomic(final: str | os.PathLike, text: str) -> None:
    write_bytes_atomic(final, text.encode("utf-8"))


def write_figure_atomic(fig, final: str | os.PathLike, dpi: float | None = None) -> Path:
    """Save a matplotlib figure atomically (format from the suffix, PNG by default) and close it."""
    # lazy: matplotlib draws figures only
    import matplotlib.pyplot as plt

    final = Path(final)
    fmt = final.suffix.lstrip(".") or "png"
    with atomic_path(final, suffix=f".{fmt}") as tmp:
        fig.savefig(tmp, dpi=dpi, format=fmt)
    plt.close(fig)
    return final
