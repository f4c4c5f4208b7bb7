"""The small camera size that keeps simulator tests fast, and the test data folder."""

from pathlib import Path

#: The folder of the test data files (``square_loop.map``).
DATA = Path(__file__).parents[1] / "data"
#: A camera image of 80 x 60 pixels: enough for the checks, a quarter of the default's cost.
SMALL = {"width": 80, "height": 60}
