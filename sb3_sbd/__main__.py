"""``python -m sb3_sbd <command>``: see :mod:`sb3_sbd.experiments.cli`."""

import sys

from sb3_sbd.experiments.cli import main

sys.exit(main())
