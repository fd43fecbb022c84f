"""Test configuration.

Under CI (the ``CI`` environment variable, set by ``.ci/run``'s caller) hypothesis runs
derandomized: the property and fuzz tests then draw the same examples on every run, so a CI
verdict is reproducible.  Locally they draw fresh examples each run and keep searching.
"""

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
