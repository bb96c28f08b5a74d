"""The MCAP file sink of a run: one topic ``/<unit>`` per recorded unit, for Foxglove and analysis.

:class:`Recorder` copies each step's bus row into a preallocated block. A full block (1000
steps), or what the block holds when the writer thread asks for it (every 100 ms of wall time
without a chunk), is encoded (cosim.recording.encoder) and handed to the writer thread, which
compresses it into one zstd chunk, writes it with its message indexes and hands it to the
operating system — so a killed run loses at most the last 1000 steps or 100 ms, and its file
reads up to its last chunk (``flexcosim recover`` makes it a standard MCAP file again).

Space for the file's ending (stop record, summary, footer) is reserved on disk ahead of the
data (``posix_fallocate``), so a full disk or a file-size limit ends the recording cleanly: the
chunk that does not fit is not written and the ending goes into the reserve. :meth:`close`
writes the stop record and the summary (cosim.recording.mcap_file) and cuts off the reserve.
"""

from __future__ import annotations

import errno
import os
import queue
import threading
import time
from collections.abc import Sequence
from os import PathLike
from typing import BinaryIO

import numpy as np
import zstandard
from mcap.records import Metadata

from cosim.recording import mcap_file
from cosim.recording.channels import ChannelSpec
from cosim.recording.encoder import Block, Encoding

_ZSTD_LEVEL = -3  # fast: values are mostly incompressible mantissas anyway
#: Bytes kept for the stop record in the reserve; a longer reason is cut to fit.
STOP_RECORD_LIMIT = 4096
_SYNC_INTERVAL = 1.0  # s: the writer thread asks the disk to persist at most this often
#: posix_fallocate errors that mean "this file system cannot reserve", not "no space"
_NO_FALLOCATE = {errno.EOPNOTSUPP, errno.EINVAL, errno.ENODEV, errno.ESPIPE}


class WriteError(OSError):
    """The recording could not be written; the message names the file and the cause."""


class Recorder:
    """Writes the bus of a run to an indexed MCAP file at ``path`` (a path, truncated, or a
    file object opened for binary writing, which the recorder closes).

    ``step``: communication step [s]; ``channels``: the recorded units; ``metadata``: name ->
    {key: value} records written at start; ``block_steps``: steps per chunk at most (rounded
    up to a multiple of the periods' lcm); ``flush_interval``: at most this many seconds [s]
    of wall time between chunks while steps come; ``name``: the file as error messages name
    it (default ``path``); ``scene``: the run's scene (cosim.recording.scene.SceneSpec), drawn
    from the same rows as the topic ``/scene``. Use as a context manager or call :meth:`close`.
    """

    def __init__(
        self,
        path: str | PathLike | BinaryIO,
        step: float,
        channels: Sequence[ChannelSpec],
        metadata: dict[str, dict[str, str]],
        block_steps: int = 1000,
        flush_interval: float = 0.1,
        name: str | None = None,
        scene=None,
    ):
        if "stop" in metadata:
            raise ValueError('metadata name "stop" is reserved for close()')
        self._encoding = encoding = Encoding(channels, step, scene)
        self._step = step
        self._step_ns = encoding.step_ns
        self._L = encoding.lcm
        self._rows = -(-max(block_steps, 1) // self._L) * self._L
        self._index = mcap_file.Index(*encoding.records)
        self._k0 = 0  # steps handed to the writer thread
        self._i = 0  # rows in the block buffer
        self._flush_at = self._rows  # rows at which append hands the block over
        self._bus: list[np.ndarray] | None = None  # row views of the block buffer
        #: 1 while the writer thread asks for the block (a loop in C ends its block on it)
        self.flush_request = np.zeros(1, np.intc)
        self._block: Block | None = None
        self._closed = False
        self._error: WriteError | None = None  # the first write failure
        self._raised = False  # that failure has been raised to the caller
        self._written = 0  # steps on disk
        #: the file ends with a stop record and a footer (it is a standard MCAP file)
        self.finalized = False
        self._zstd = zstandard.ZstdCompressor(level=_ZSTD_LEVEL)
        if isinstance(path, (str, PathLike)):
            self.name = name or os.fspath(path)
            self._file = open(path, "w+b", buffering=0)
        else:
            self.name = name or str(getattr(path, "name", "the recording"))
            self._file = path
        self._fd = self._file.fileno()
        try:
            head = mcap_file.start(self._index, metadata)
            self._ending_base = len(self._ending(0, _padding_stop(), summary=True))
            self._reserving = True
            self._allocated = 0
            self._good = 0  # bytes of complete records: where the ending goes
            self._reserve(len(head))
            _write_at(self._fd, 0, head)
            self._good = len(head)
        except OSError as exc:
            self._file.close()
            raise self._write_error(exc) from None
        self._last_sync = time.monotonic()
        # zstd and file writes release the GIL: chunks compress and write beside the stepping
        self._flush_interval = flush_interval
        self._jobs: queue.Queue = queue.Queue(maxsize=1)
        self._thread = threading.Thread(target=self._writer, name="mcap-writer", daemon=True)
        self._thread.start()

    @property
    def steps(self) -> int:
        """Steps appended so far."""
        return self._k0 + self._i

    @property
    def recorded(self) -> int:
        """Steps on disk (after :meth:`close`: the steps the file holds)."""
        return self._written

    def append(self, bus: np.ndarray) -> None:
        """Records the bus row (n_bus,) float64 of the next step k = 0, 1, 2, ...
        Raises WriteError (once) when the file could not be written."""
        if self._bus is None:
            self._allocate(len(bus))
        i = self._i
        self._bus[i][:] = bus
        i += 1
        self._i = i
        if i >= self._flush_at:
            self._write_chunk(final=False)

    def free_rows(self, width: int) -> np.ndarray:
        """For a loop that writes rows itself (cosim.core.native_loop): the block buffer's
        rows (at least one, of ``width`` float64) that the next steps fill before the block is
        handed over; report them with :meth:`wrote_rows`."""
        if self._bus is None:
            self._allocate(width)
        i = self._i
        return self._block.bus[i:max(min(self._flush_at, self._rows), i + 1)]

    def wrote_rows(self, n: int) -> None:
        """The next ``n`` rows of :meth:`free_rows` hold steps; as ``n`` calls of
        :meth:`append` (raises WriteError once when the file could not be written)."""
        self._i += n
        if self._i >= self._flush_at:
            self._write_chunk(final=False)

    def flush(self) -> None:
        """Waits until every block handed over is on disk (rows not yet handed over stay)."""
        self._jobs.join()

    def close(self, status: str, reason: str = "", extra: dict[str, str] | None = None) -> None:
        """Writes the last chunk, metadata "stop" {**extra, status, reason, steps, t_end} and
        the summary, and closes the file; ``steps`` is the number of steps the file holds and
        ``t_end`` [s] the time of the last (repr of a float). After a
        write failure the file ends after its last complete chunk, the stop record says
        "error" and why, and the failure is raised here unless :meth:`append` raised it. Later
        calls do nothing."""
        if self._closed:
            return
        self._closed = True
        try:
            if self._error is None and self._i:
                try:
                    self._write_chunk(final=True)
                except WriteError:
                    self._raised = False  # raised below, after the file is ended
            self._jobs.put(None)
            self._thread.join()
            if self._error is not None and not self._raised:
                status, reason = "error", str(self._error)
            stop = {**(extra or {}), "status": status, "reason": reason,
                    "steps": str(self._written),
                    "t_end": repr(max(self._written - 1, 0) * self._step)}
            self._finish(stop)
        finally:
            self._file.close()
        if self._error is not None and not self._raised:
            self._raised = True
            raise self._error

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc is None:
            self.close("completed")
        else:
            self.close("error", f"{type(exc).__name__}: {exc}")

    # --- stepping thread ---------------------------------------------------------------
    def _allocate(self, width: int) -> None:
        if self._closed:
            raise ValueError("Recorder is closed")
        self._block = self._encoding.block(self._rows, width)
        self._bus = list(self._block.bus)

    def _write_chunk(self, final: bool) -> None:
        """Hands the block's rows to the writer thread: all of them (``final``) or a whole
        number of super-steps, moving the rest (< lcm rows) to the block's front."""
        self._flush_at = self._rows
        self.flush_request[0] = 0
        if self._error is not None:  # the file ends at its last complete chunk: drop the rows
            self._k0 += self._i
            self._i = 0
            if not self._raised:
                self._raised = True
                raise self._error
            return
        i = self._i
        n = i if final else i - i % self._L
        if n == 0:
            self._flush_at = self._L
            return
        data, indexes = self._block.encode(self._k0, n)
        self._jobs.put((bytes(data), indexes, self._k0, n))
        self._k0 += n
        rest = i - n
        if rest:
            self._block.bus[:rest] = self._block.bus[n:i]
        self._i = rest

    # --- writer thread -----------------------------------------------------------------
    def _writer(self) -> None:
        """Writes the chunks handed over; asks for one after ``flush_interval`` without."""
        while True:
            try:
                job = self._jobs.get(timeout=self._flush_interval)
            except queue.Empty:
                self._flush_at = 0  # the next append hands over what the block holds
                self.flush_request[0] = 1
                continue
            try:
                if job is None:
                    return
                if self._error is None:
                    self._put_chunk(*job)
            except BaseException as exc:  # the run goes on to close the file with what it has
                self._error = self._write_error(exc)
            finally:
                self._jobs.task_done()

    def _put_chunk(self, data: bytes, indexes: dict[int, np.ndarray], k0: int, n: int) -> None:
        """Compress and write one chunk group at the end of the complete data, keeping the
        reserve for the ending behind it; on failure the file is left as it was."""
        (chunk, index), chunk_index, counts, end_time = mcap_file.chunk_group(
            self._good, data, indexes, k0 * self._step_ns, self._zstd.compress)
        size = len(chunk) + len(index)
        self._reserve(self._good + size, mcap_file.record_bytes(chunk_index))
        _write_at(self._fd, self._good, chunk)
        _write_at(self._fd, self._good + len(chunk), index)
        self._good += size
        mcap_file.add_chunk(self._index, chunk_index, counts, end_time)
        self._written = k0 + n
        now = time.monotonic()
        if now - self._last_sync >= _SYNC_INTERVAL:
            os.fdatasync(self._fd)
            self._last_sync = now

    def _reserve(self, data_end: int, chunk_index: bytes = b"") -> None:
        """Makes sure the disk holds room up to ``data_end`` plus the ending of a file with one
        more chunk index (``chunk_index``, its record): raises OSError if not."""
        if not self._reserving:
            return
        self._ending_base += len(chunk_index)
        end = data_end + self._ending_base
        if end > self._allocated:
            try:
                os.posix_fallocate(self._fd, self._allocated, end - self._allocated)
            except OSError as exc:
                if exc.errno not in _NO_FALLOCATE:
                    self._ending_base -= len(chunk_index)
                    raise
                self._reserving = False  # best effort: the ending is written if it fits
                return
            self._allocated = end

    # --- the ending --------------------------------------------------------------------
    def _ending(self, offset: int, stop: dict[str, str], summary: bool) -> bytes:
        return mcap_file.ending(offset, self._index, stop, summary)

    def _finish(self, stop: dict[str, str]) -> None:
        """Writes the ending after the complete data, cut to the reserve: with the summary, or,
        if that fails, without it (still a valid MCAP file); drops any bytes after it."""
        stop = _fit_stop(stop)
        for summary in (True, False):
            data = self._ending(self._good, stop, summary)
            try:
                _write_at(self._fd, self._good, data)
                os.ftruncate(self._fd, self._good + len(data))
                self.finalized = True
                return
            except OSError as exc:
                if self._error is None:
                    self._error = self._write_error(exc)
                try:
                    os.ftruncate(self._fd, self._good)
                except OSError:
                    pass

    def _write_error(self, exc: BaseException) -> WriteError:
        if isinstance(exc, WriteError):
            return exc
        cause = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        code = f" (errno {exc.errno})" if isinstance(exc, OSError) and exc.errno else ""
        error = WriteError(f"cannot write {self.name}: {cause}{code}")
        error.errno = getattr(exc, "errno", None)
        return error


def _write_at(fd: int, offset: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        written = os.pwrite(fd, view, offset)
        view, offset = view[written:], offset + written


def _padding_stop() -> dict[str, str]:
    """A stop record of STOP_RECORD_LIMIT bytes (the size the reserve keeps for it)."""
    size = len(mcap_file.record_bytes(Metadata(name="stop", metadata={"reason": ""})))
    return {"reason": "x" * (STOP_RECORD_LIMIT - size)}


def _fit_stop(stop: dict[str, str]) -> dict[str, str]:
    """``stop`` with its reason cut (ending in "…") so that its record fits STOP_RECORD_LIMIT."""
    size = len(mcap_file.record_bytes(Metadata(name="stop", metadata=stop)))
    if size <= STOP_RECORD_LIMIT:
        return stop
    reason = stop.get("reason", "").encode()
    keep = max(len(reason) - (size - STOP_RECORD_LIMIT) - 3, 0)
    return {**stop, "reason": reason[:keep].decode(errors="ignore") + "…"}
