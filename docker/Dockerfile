# Image of the EV drive SIL rig, built from the same setup script as a developer machine.
# Docker cannot run on the development machines of this project: this file is kept simple and
# correct by reading (see docker/README.md).
FROM python:3.11-slim-bookworm
RUN apt-get update && apt-get install -y --no-install-recommends git && rm -rf /var/lib/apt/lists/*
WORKDIR /rig
COPY requirements.txt requirements-nodeps.txt constraints.txt ./
COPY scripts/ scripts/
COPY src/ src/
COPY ros2_ws/ ros2_ws/
COPY benchmarks/ benchmarks/
COPY tests/ tests/
COPY examples/ examples/
COPY docs/ docs/
COPY pyproject.toml README.md ./
# torch==2.13.0 from a stock PyPI is the CUDA build (GBs); point PIP_INDEX_URL / PIP_EXTRA_INDEX_URL
# at a CPU wheel index at build time if the image should stay small.
RUN PYTHON=python3 bash scripts/setup.sh
ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
CMD ["bash", "scripts/run_main.sh"]
