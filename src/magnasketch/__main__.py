"""``python -m magnasketch`` runs the command line."""

from magnasketch.cli import main

main()
