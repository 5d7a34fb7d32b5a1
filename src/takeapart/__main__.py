"""``python -m takeapart``: the ``takeapart`` command, for an environment whose scripts are not on PATH."""

import sys

from takeapart.cli import main

if __name__ == "__main__":
    sys.exit(main())
