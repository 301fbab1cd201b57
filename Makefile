# Reparto: `make run` runs the default delivery, `make test` the test suite.
# Both set up from nothing (.venv, the project, a CPU Vulkan driver if needed)
# and are idempotent.

PYTHON  ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed-stamp
RENDER  := $(VENV)/.renderer-stamp
BROWSER := $(VENV)/.browser-stamp
MISSION ?= missions/deliver_parcel.yaml
ARGS    ?=

.PHONY: setup run test lint bench renderer browser ts-reader clean

setup: $(STAMP) $(RENDER)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -e '.[test,bench]'
	touch $@

# Only where SAPIEN finds no Vulkan device that renders: install Mesa's
# lavapipe from bookworm-backports (Mesa 25; bookworm's Mesa 22 lacks what
# SAPIEN needs), added from the machine's own Debian archive (its mirror)
# by tools/apt-backports.sh. Needs root or sudo; otherwise stop with what to install.
$(RENDER): $(STAMP)
	@if $(BIN)/python -m reparto.framework.doctor >/dev/null 2>&1; then \
	  echo "renderer: ok"; \
	else \
	  SUDO=""; [ "$$(id -u)" = 0 ] || SUDO="sudo -n"; \
	  if [ -n "$$SUDO" ] && ! sudo -n true 2>/dev/null; then \
	    $(BIN)/python -m reparto.framework.doctor; \
	    echo "make: run the commands above as root, then 'make' again" >&2; exit 1; \
	  fi; \
	  echo "renderer: installing mesa-vulkan-drivers from bookworm-backports"; \
	  $$SUDO sh tools/apt-backports.sh && \
	  $$SUDO apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq -t bookworm-backports mesa-vulkan-drivers >/dev/null && \
	  $(BIN)/python -m reparto.framework.doctor; \
	fi
	touch $@

renderer: $(RENDER)

# The viewer's browser tests drive Debian's chromium (headless, through
# Playwright): install it where it is missing. Needs root or sudo.
$(BROWSER): $(STAMP)
	@if command -v chromium >/dev/null 2>&1; then \
	  echo "browser: ok ($$(command -v chromium))"; \
	else \
	  SUDO=""; [ "$$(id -u)" = 0 ] || SUDO="sudo -n"; \
	  if [ -n "$$SUDO" ] && ! sudo -n true 2>/dev/null; then \
	    echo "make: the viewer tests need chromium: run 'apt-get install chromium' as root, then 'make test' again" >&2; exit 1; \
	  fi; \
	  echo "browser: installing chromium"; \
	  $$SUDO apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq chromium >/dev/null; \
	fi
	touch $@

browser: $(BROWSER)

# The independent TypeScript log reader (tests/log/test_ts_reader.py): its
# npm packages at the versions pinned in package-lock.json. Without npm the
# test skips and says why.
TSREADER := tests/ts_reader/node_modules/.package-lock.json
$(TSREADER): tests/ts_reader/package-lock.json
	@if command -v npm >/dev/null 2>&1; then \
	  cd tests/ts_reader && npm ci --no-audit --no-fund --loglevel=error; \
	else \
	  echo "ts-reader: npm not found: the TypeScript reader test will be skipped"; \
	fi

ts-reader: $(TSREADER)

run: setup
	$(BIN)/reparto run $(MISSION) $(ARGS)

# ruff (lint and format) and mypy on framework/, configured in pyproject.toml
lint: setup
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

test: lint $(BROWSER) $(TSREADER)
	$(BIN)/python -m pytest -q $(ARGS)

bench: setup
	$(BIN)/python bench/run_all.py

clean:
	rm -rf $(VENV) runs .pytest_cache tests/ts_reader/node_modules
