"""Test configuration: deterministic property-based tests on CI."""

import os

from hypothesis import settings

# On CI (CI=true) hypothesis draws the same examples every run, so a red build is reproducible
# and never the luck of a new draw; locally it explores new examples each run.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
