"""User-facing tools: the ``car`` command, scenario files, headless and ROS runs, reports, benchmarks."""
