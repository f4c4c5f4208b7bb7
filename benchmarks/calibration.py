"""Print the calibration step counts against the paper's (Sec. IV.B).

python benchmarks/calibration.py
"""

from qexplore.envs.calibration import measure
from qexplore.envs.config import CorridorConfig

if __name__ == "__main__":
    config = CorridorConfig(width=160, height=120)
    result = measure(config)
    print(
        f"speed {config.linear_speed} m/s, turn {config.angular_speed} rad/s, "
        f"period {config.control_period} s ({config.linear_speed * config.control_period:.2f}"
        " m per step)"
    )
    print(
        f"straight: driving straight ends at the end wall after {result.straight_steps} steps "
        "(paper: 30 rewarded steps, then the end: score -20)"
    )
    print(
        f"circular: centre-line lap in {result.circular_lap_steps} steps "
        "(paper: about 130; target 120-140)"
    )
