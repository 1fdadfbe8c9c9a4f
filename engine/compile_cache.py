"""numba's compile cache, when it cannot be written: this run goes on, the next compiles again.

numba compiles each kernel once and writes it to its cache (``__pycache__`` beside the source, or the user's cache
folder). A full disk, a quota or a file-size limit made that write raise, so a command whose own output was fine
failed with ``error: [Errno 27] File too large`` and no file named. :func:`tolerate_cache_write_failures` makes a
failed cache write one warning: the kernel is compiled and runs; only the next run's start is slower.
"""

from __future__ import annotations

import warnings

_installed = False


def tolerate_cache_write_failures() -> None:
    """From now on in this process, a kernel whose cache cannot be written is said once, as a warning, not raised."""
    global _installed
    if _installed:
        return
    from numba.core import caching

    save = caching.Cache.save_overload
    said: list[bool] = []

    def save_overload(self, sig, data) -> None:
        try:
            save(self, sig, data)
        except OSError as exc:
            if not said:
                warnings.warn(f"{self.cache_path}: numba cannot write its compile cache ({exc.strerror or exc}); "
                              "this run goes on, and the next compiles its kernels again", stacklevel=2)
                said.append(True)

    caching.Cache.save_overload = save_overload
    _installed = True
