"""Suite-wide test settings.

Hypothesis runs derandomized (the same examples on every run and machine), so that CI is
reproducible; property tests still explore their ``max_examples`` cases, and a wider search
is ``pytest --hypothesis-profile=explore``.
"""

from hypothesis import settings

settings.register_profile("default", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile("default")
