"""Start the real `pneumatics` node main() with the nidaqmx interpreter layer faked.

Usage (as a child process of a test): python run_pneumatics_fake_daq.py --ros-args ...
The real nidaqmx package runs unchanged above fake_daqmx.FakeInterpreter; see fake_daqmx.py.
"""
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import fake_daqmx  # noqa: E402

fake_daqmx.install()

from soft_quad_pneumatics.pneumatics_node import main  # noqa: E402

sys.exit(main(sys.argv))
