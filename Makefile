# The README's two commands. Each sets up its own virtualenv on a fresh machine:
# torch first with pip (the local CPU wheel 2.13.0, which pip's configuration here points to), then the package
# with uv, so no CUDA build is resolved: uv keeps the installed torch, and resolves and downloads the rest in
# parallel, where pip takes several times longer.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
UV_PIP := $(BIN)/uv pip install --quiet --python $(BIN)/python
TORCH_STAMP := $(VENV)/.torch-installed
STAMP := $(VENV)/.swift_pyg-installed
TEST_STAMP := $(VENV)/.swift_pyg-test-extras
DEMO_OUT ?= demo_output
# pytest's worker processes (pytest-xdist): one per core; each test file runs in one worker, whole
TEST_WORKERS ?= auto

.PHONY: install demo test test-numpy2 clean

install: $(STAMP)

$(TORCH_STAMP):
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet torch==2.13.0 uv
	touch $@

# (for a virtualenv made before the Makefile installed uv)
$(BIN)/uv: | $(TORCH_STAMP)
	$(BIN)/pip install --quiet uv

$(STAMP): $(TORCH_STAMP) $(BIN)/uv setup.cfg pyproject.toml
	$(UV_PIP) -e '.[test,train]'
	touch $@

demo: $(STAMP)
	$(BIN)/swift-pyg demo --out $(DEMO_OUT)

# The tests also run SUMO (extra sumo, ~530 MB), the nuScenes devkit and Lanelet2 (extra interaction), which the
# demo does not need: one resolve of every extra the tests use (it installs what the demo needs too);
# ruff (extra test) lints and checks the formatting first.
TEST_EXTRAS ?= test,train,sumo,nuscenes,interaction
PIP_EXTRA ?=
# The fused CPU kernels need torch alone: they compile (once, cached) from the source tree while uv installs the
# extras, instead of after them or inside the first test that needs them while the other worker waits.
KERNELS := PYTHONPATH=$(CURDIR) $(BIN)/python -c "from swift_pyg import kernels; kernels.load()"
$(TEST_STAMP): $(TORCH_STAMP) $(BIN)/uv setup.cfg pyproject.toml
	$(KERNELS) & build=$$!; \
	$(UV_PIP) -e '.[$(TEST_EXTRAS)]' $(if $(PIP_EXTRA),'$(PIP_EXTRA)'); installed=$$?; \
	wait $$build; exit $$installed
	touch $@ $(STAMP)

test: $(TEST_STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(KERNELS)
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile --no-loadscope-reorder --durations=25

# The suite on numpy 2, in a virtualenv of its own: the nuScenes devkit pins numpy<2, so its extra (and the
# nuScenes tests, which skip without it) stay out; everything else is what `make test` installs.
NUMPY2_VENV ?= .venv-numpy2
test-numpy2:
	$(MAKE) test VENV=$(NUMPY2_VENV) TEST_EXTRAS=test,train,sumo,interaction PIP_EXTRA='numpy>=2'

clean:
	rm -rf $(VENV) $(NUMPY2_VENV) $(DEMO_OUT) benchmarks/results
