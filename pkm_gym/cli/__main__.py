"""``python -m pkm_gym.cli``: the ``pkm-gym`` command."""

import sys

from pkm_gym.cli import main

sys.exit(main())
