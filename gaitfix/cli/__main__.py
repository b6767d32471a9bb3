"""``python -m gaitfix.cli``: the same as the ``gaitfix`` command."""

from gaitfix.cli import main

main()
