"""Commands of this stage register onto magnasketch.cli.app here."""
