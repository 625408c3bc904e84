"""``python -m flexfmu.cli ...``, as the ``flexfmu`` console script."""
import sys

from . import main

sys.exit(main())
