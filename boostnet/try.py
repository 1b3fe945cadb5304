"""``python -m boostnet.try``: controllers on one scenario in seconds (the code is
:mod:`boostnet.trycmd`: ``try`` is a Python keyword, so ``import boostnet.try`` cannot be written)."""

import sys

from boostnet.trycmd import main

if __name__ == "__main__":
    sys.exit(main())
