"""Results settings: re-exported from :mod:`magnasketch.config.results` (``cfg.results``)."""

from magnasketch.config.results import *  # noqa: F403
from magnasketch.config.results import DEFAULT_RESULTS, ResultsConfig

__all__ = ["ResultsConfig", "DEFAULT_RESULTS"]
