"""rosbag2's compression, undone: split files compressed whole, or every message on its own.

``ros2 bag record --compression-mode file|message --compression-format zstd`` (rosbag2's one
compression plugin, in every ROS 2 release) writes either each closed split file as one zstd
stream (``walk_0.db3.zstd``, ``walk_0.mcap.zstd``) or each message's serialized payload as its
own zstd frame inside an uncompressed split file. metadata.yaml says which
(``compression_mode``, ``compression_format``). Both are read with the zstandard library;
a stream or frame that ends early is an error, never a shorter log.
"""

from __future__ import annotations

import os
from pathlib import Path

from gaitsym.errors import InputError

FORMATS = ("zstd",)
"""The compression formats gaitsym undoes (rosbag2's own plugin writes only zstd)."""

_READ = 1 << 20


def decompress_file(src: Path, dst: Path) -> int:
    """Write the zstd stream in ``src`` (one or more frames) decompressed to ``dst``; its
    size in bytes. InputError if ``src`` is not zstd or ends inside a frame (``dst`` is then
    removed), or if ``dst`` cannot be written."""
    import zstandard

    unzstd = zstandard.ZstdDecompressor()
    frame = unzstd.decompressobj()
    inside = False  # fed bytes of a frame that has not ended
    written = 0
    try:
        with open(src, "rb") as fin, open(dst, "wb") as fout:
            while data := fin.read(_READ):
                while data:
                    out = frame.decompress(data)
                    fout.write(out)
                    written += len(out)
                    if frame.eof:  # a frame ended: what follows is the next one
                        data, frame, inside = frame.unused_data, unzstd.decompressobj(), False
                    else:
                        data, inside = b"", True
        if inside:
            raise InputError(
                f"{src}: the zstd stream ends inside a frame (the file is cut: was the "
                "recording stopped while rosbag2 compressed it?); nothing of it was read"
            )
    except zstandard.ZstdError as exc:
        dst.unlink(missing_ok=True)
        raise InputError(f"{src}: not a readable zstd stream ({exc}); check the file") from None
    except OSError as exc:
        dst.unlink(missing_ok=True)
        raise InputError(
            f"{src}: cannot decompress it into {dst.parent} ({exc.strerror or exc}); free "
            "disk space there or point TMPDIR at a folder with room for the decompressed bag"
        ) from None
    except InputError:
        dst.unlink(missing_ok=True)
        raise
    return written


class MessageDecompressor:
    """Undoes rosbag2's per-message compression: each payload is one zstd frame."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        import zstandard

        self._path = path
        self._error = zstandard.ZstdError
        self._unzstd = zstandard.ZstdDecompressor()

    def __call__(self, payload: bytes, topic: str, log_time_ns: int) -> bytes:
        """The payload decompressed; InputError naming the message if it is no whole frame."""
        try:
            return self._unzstd.decompress(payload)
        except self._error:  # also a frame that does not state its size: stream it
            pass
        try:
            frame = self._unzstd.decompressobj()
            out = frame.decompress(payload)
            if frame.eof:
                return out
            why = "the frame is cut"
        except self._error as exc:
            why = str(exc)
        raise InputError(
            f"{self._path}: the message on {topic} at log time {log_time_ns} ns is not a whole "
            f"zstd frame ({why}), though metadata.yaml says every message is compressed; the "
            "bag is damaged"
        )
