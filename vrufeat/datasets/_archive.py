"""Read the files of an annotation data set from a folder or an archive, without extracting it."""

import hashlib
import queue
import shutil
import subprocess
import tarfile
import threading
import zipfile
from pathlib import Path

_BUFFER = 1 << 20
#: Block size of tarfile's stream reader, which copies its whole block on every read
#: (each member's header and data): 16 KiB costs half the CPU time of 1 MiB.
_TAR_BLOCK = 1 << 14


class AnnotationFiles:
    """The annotation files of one copy of a data set: a folder, a tar or a zip archive.

    Archives are streamed: a ``.tar.xz`` is decompressed by the ``xz`` program
    (on another core) where it is installed, and read in a background thread,
    so that the caller parses one file while the next is decompressed.

    Parameters
    ----------
    path : str or path-like
        The data set folder (holding ``folders[0]``), a folder holding
        ``name/``, or a tar (any compression) or zip archive of either.
    folders : tuple of str
        The top-level folders to read; the first must exist in a folder copy.
    name : str
        Name of the data set, used in messages and as the sub-folder a
        ``path`` may hold.
    suffixes : tuple of str, default=(".xml", ".txt")
        Endings of the files to read.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist or a folder lacks ``folders[0]``.
    ValueError
        If ``path`` is a file but no tar or zip archive.
    """

    def __init__(self, path, folders, name, suffixes=(".xml", ".txt")):
        path = Path(path).expanduser()
        self.folders, self.name, self.suffixes = tuple(folders), name, tuple(suffixes)
        if not path.exists():
            raise FileNotFoundError(f"{name} annotations not found: {path}")
        self.path = path
        self.root = None
        if path.is_dir():
            main = self.folders[0]
            root = path if (path / main).is_dir() else path / name
            if not (root / main).is_dir():
                raise FileNotFoundError(f"no {main}/ folder in {path} (nor in {path}/{name})")
            self.root = root
        elif not (tarfile.is_tarfile(path) or zipfile.is_zipfile(path)):
            raise ValueError(f"{path} is neither a folder nor a tar or zip archive of {name}")

    def digest(self):
        """Hash of the content of every file read (or of the archive)."""
        h = hashlib.blake2b(digest_size=16)
        if self.root is None:
            with open(self.path, "rb") as f:
                for chunk in iter(lambda: f.read(_BUFFER), b""):
                    h.update(chunk)
            return h.hexdigest()
        for name, data in self._folder_files():
            h.update(name.encode() + b"\0" + len(data).to_bytes(8, "little") + data)
        return h.hexdigest()

    def names(self):
        """The paths (relative to the data set root) of the files :meth:`files` yields, from
        a folder's listing or a zip's directory; None for a tar, whose names are known only
        once it is read."""
        if self.root is not None:
            return [name for name, _ in self._folder_files(read=False)]
        if zipfile.is_zipfile(self.path):
            with zipfile.ZipFile(self.path) as archive:
                names = [None if info.is_dir() else self._relative(info.filename)
                         for info in archive.infolist()]
            return [name for name in names if name is not None]
        return None

    def files(self):
        """Yield ``(path relative to the data set root, bytes)`` of every file read."""
        if self.root is not None:
            yield from self._folder_files()
        elif zipfile.is_zipfile(self.path):
            yield from self._zip_files()
        else:
            yield from _prefetch(self._tar_files())

    def _relative(self, name):
        """``name`` from the first of ``folders`` on, or None to skip it."""
        parts = name.split("/")
        while parts and parts[0] not in self.folders:
            parts = parts[1:]
        return "/".join(parts) if parts and parts[-1].endswith(self.suffixes) else None

    def _folder_files(self, read=True):
        for kind in self.folders:
            folder = self.root / kind
            if not folder.is_dir():
                continue
            for file in sorted(folder.rglob("*")):
                if file.is_file() and file.suffix in self.suffixes:
                    yield (file.relative_to(self.root).as_posix(),
                           file.read_bytes() if read else None)

    def _zip_files(self):
        try:
            with zipfile.ZipFile(self.path) as archive:
                for info in archive.infolist():
                    name = None if info.is_dir() else self._relative(info.filename)
                    if name is not None:
                        yield name, archive.read(info)
        except (zipfile.BadZipFile, EOFError, OSError) as exc:
            raise ValueError(f"corrupt {self.name} archive {self.path}: {exc}") from exc

    def _tar_files(self):
        xz = shutil.which("xz") if self.path.name.endswith((".xz", ".txz")) else None
        # The xz program decompresses on another core; the tarfile module would do it
        # in this process, under the same GIL as the parsing.
        proc = subprocess.Popen([xz, "-dc", str(self.path)], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, bufsize=_BUFFER) if xz else None
        try:
            with (tarfile.open(fileobj=proc.stdout, mode="r|", bufsize=_TAR_BLOCK) if proc
                  else tarfile.open(self.path, "r:*")) as archive:
                for member in archive:
                    name = self._relative(member.name) if member.isfile() else None
                    if name is not None:
                        yield name, archive.extractfile(member).read()
        except (tarfile.TarError, EOFError, OSError) as exc:
            raise ValueError(f"corrupt {self.name} archive {self.path}: {exc}") from exc
        finally:
            if proc is not None:
                proc.stdout.close()
                error = proc.stderr.read().decode(errors="replace").strip()
                if proc.wait() != 0 and error:
                    raise ValueError(f"corrupt {self.name} archive {self.path}: {error}")


def _prefetch(iterator, size=32):
    """Run ``iterator`` in a thread: xz decompression releases the GIL, parsing overlaps."""
    q = queue.Queue(maxsize=size)
    done = object()
    stop = threading.Event()

    def work():
        try:
            for item in iterator:
                if stop.is_set():
                    return
                q.put(item)
        except BaseException as exc:  # re-raised in the consumer
            q.put(exc)
        finally:
            q.put(done)

    thread = threading.Thread(target=work, daemon=True)
    thread.start()
    try:
        while True:
            item = q.get()
            if item is done:
                return
            if isinstance(item, BaseException):
                raise item
            yield item
    finally:
        stop.set()
        while thread.is_alive():
            try:
                q.get_nowait()
            except queue.Empty:
                thread.join(0.01)
