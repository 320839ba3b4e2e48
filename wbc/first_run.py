"""One line on stderr when numba compiles the control kernels (a cold cache: the first run).

The kernels are compiled on their first call and cached on disk (``cache=True``), so the first
tick of a fresh install spends under a minute of CPU in numba (measured for the stack of
``examples.panda_reach`` with ``python -m bench.cold_start``: 46 s of CPU for the first tick, 54 s
for the process, on two heavily shared cores; bench/NOTES.md step 27) and later processes load
them in a fraction of a second (0.10 s of CPU for the first tick). numba triggers its
``numba:compile`` event only on a cache miss, so the
notice costs nothing on a warm cache and nothing per tick: :class:`CompileNotice` listens for that
event and logs :data:`MESSAGE` (logger ``wbc``, level WARNING, which Python prints to stderr when
logging is not configured) the first time one of wbc's kernels misses the cache.
"""

from __future__ import annotations

import logging
from typing import Any

from numba.core import event

#: The one line printed while the kernels compile.
MESSAGE = (
    "wbc: numba is compiling the control kernels "
    "(first run only: under a minute of CPU; cached on disk afterwards)"
)

logger = logging.getLogger("wbc")


class CompileNotice(event.Listener):
    """Log :data:`MESSAGE` once, when numba starts compiling a function of package ``package``."""

    def __init__(self, package: str = "wbc") -> None:
        self.package = package
        self.announced = False

    def on_start(self, event: event.Event) -> None:
        if self.announced:
            return
        dispatcher: Any = (event.data or {}).get("dispatcher")
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
        if module == self.package or module.startswith(self.package + "."):
            self.announced = True
            logger.warning(MESSAGE)

    def on_end(self, event: event.Event) -> None:
        pass


def install() -> CompileNotice:
    """Register a :class:`CompileNotice` for numba's compile event and return it (called once,
    when :mod:`wbc` is imported)."""
    notice = CompileNotice()
    event.register("numba:compile", notice)
    return notice
