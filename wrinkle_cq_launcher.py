"""The ``wrinkle-cq`` console script's entry point.

Importing :mod:`wrinkle_cq` loads OCCT, numpy and numba (a second or two): a Ctrl-C or SIGTERM
(or SIGHUP) that arrives meanwhile would print Python's traceback of the import. This module, outside the
package, is all that loads before the handlers below are in place; they end the process at once
with one line (nothing has been written yet), and :func:`wrinkle_cq.cli.main` takes over the
signals once the package is loaded.
"""

import os
import signal
import sys


def _starting(signum, frame):
    os.write(2, b"wrinkle-cq: interrupted while starting; nothing was done\n")
    os._exit(128 + signum)


def main() -> int:
    signal.signal(signal.SIGINT, _starting)
    signal.signal(signal.SIGTERM, _starting)
    signal.signal(signal.SIGHUP, _starting)
    from wrinkle_cq.apps.cli import run

    return run()


if __name__ == "__main__":
    sys.exit(main())
