# Hydraulic force and position control on ROS 2 Jazzy.
#   make demo   - force-feedback scenario through the ROS graph, metrics + plot (first command)
#   make test   - every test tier (core, node, process)
#   make build  - venv + colcon build only
#   make bench  - realtime loop, baselines, kill storm, core costs, lockstep speed (23 min at 30-s runs)
#   make soak   - realtime graph for SOAK_DURATION_S (30 min), controller killed every 5 min
# Everything is incremental: an unchanged tree neither reinstalls nor rebuilds.

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
# DDS on loopback UDP only (every recipe's script also sources scripts/env.sh, which sets the same).
export FASTRTPS_DEFAULT_PROFILES_FILE := $(CURDIR)/hydraulic_common/hydraulic_common/dds/loopback_udp.xml
export ROS_AUTOMATIC_DISCOVERY_RANGE := SYSTEM_DEFAULT

PACKAGES := hydraulic_interfaces hydraulic_models hydraulic_common hydraulic_plant_sim \
            hydraulic_controllers stewart_observer hydraulic_recording hydraulic_identification \
            hydraulic_scenarios
SOURCES := $(shell find $(PACKAGES) -type f -not -path '*/__pycache__/*' -not -name '*.pyc')
ROS2_SUBSET := $(shell find tools/ros2_subset -type f \( -name '*.py' -o -name '*.toml' \) -not -path '*/build/*')
VENV_STAMP := .venv/.setup-stamp
BUILD_STAMP := install/.build-stamp

.PHONY: all setup build test test-core test-node test-process demo bench soak clean

all: build

setup: $(VENV_STAMP)

$(VENV_STAMP): requirements.txt requirements-ros-wheels.txt scripts/setup_venv.sh scripts/ros_mode.sh \
               $(ROS2_SUBSET)
	scripts/setup_venv.sh

build: $(BUILD_STAMP)

$(BUILD_STAMP): $(VENV_STAMP) $(SOURCES)
	scripts/build.sh
	touch $@

test: $(BUILD_STAMP)
	scripts/test.sh

test-core: $(BUILD_STAMP)
	scripts/test.sh tests/core

test-node: $(BUILD_STAMP)
	scripts/test.sh tests/node

test-process: $(BUILD_STAMP)
	scripts/test.sh tests/process

demo: $(BUILD_STAMP)
	scripts/demo.sh

bench: $(BUILD_STAMP)
	scripts/bench.sh --write-docs

soak: $(BUILD_STAMP)
	scripts/soak.sh --write-docs

clean:
	rm -rf build install log out
