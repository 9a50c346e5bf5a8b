"""``python -m autosurg.cli``: the same as the ``autosurg`` console script."""

from autosurg.cli import main

main()
