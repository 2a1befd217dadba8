"""``python -m sb3_sbd.ship``: the command that ships a trained primitive, :mod:`sb3_sbd.primitives.ship`."""

import sys

from sb3_sbd.primitives.ship import main

if __name__ == "__main__":
    sys.exit(main())
