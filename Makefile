# Two commands for a fresh machine: `make demo` and `make test`.
# Both create the virtual environment in .venv first if it is missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
DEMO_OUT ?= out/focus
DEMO_RESOLUTION ?= 0.03

.PHONY: demo test test-fast venv system-deps bench clean

venv: $(STAMP)

# Open3D's shared library needs libusb, libGL and libEGL from Debian.
system-deps:
	@missing=""; \
	for lib in libusb-1.0.so.0 libGL.so.1 libEGL.so.1; do \
	  ldconfig -p | grep -q "$$lib" || missing="$$missing $$lib"; \
	done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = "0" ]; then \
	    echo "installing Debian libraries for Open3D (missing:$$missing)"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libusb-1.0-0 libgl1 libegl1 >/dev/null; \
	  else \
	    echo "warning: missing$$missing; install libusb-1.0-0 libgl1 libegl1 (as root) for Open3D" >&2; \
	  fi; \
	fi

# constraints.txt pins the versions the regression baselines were made with; the environment is
# reinstalled whenever it or pyproject.toml changes.
$(STAMP): pyproject.toml constraints.txt
	@$(MAKE) --no-print-directory system-deps
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[test,cad,notebook]'
	@touch $@

demo: $(STAMP)
	$(BIN)/autoseg-sim run focus --out $(DEMO_OUT) --resolution $(DEMO_RESOLUTION)

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow"

bench: $(STAMP)
	for s in scripts/bench_*.py; do $(BIN)/python $$s || exit 1; done

clean:
	rm -rf $(VENV) out .pytest_cache
