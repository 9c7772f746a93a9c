"""`python -m bench ...` (see bench/cli.py), once the packages it needs are known to be installed."""

import sys

from bench.requirements import install_hint, missing_requirements

if missing := missing_requirements():
    print(install_hint(missing), file=sys.stderr)
    sys.exit(2)

from bench.cli import main  # noqa: E402 - after the check: it imports pandas and the rest

sys.exit(main())
