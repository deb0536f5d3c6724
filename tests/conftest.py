import sys
from pathlib import Path

# the references live beside the tests
sys.path.insert(0, str(Path(__file__).parent))

# Property tests draw the same examples on every run (CI included): a failure is then a
# property of the code, reproducible, not of the draw.
from hypothesis import settings  # noqa: E402

settings.register_profile("papf", derandomize=True)
settings.load_profile("papf")
