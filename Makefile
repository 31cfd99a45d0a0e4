# Two commands do all the set-up on a fresh machine: `make test` and `make demo`.
# Both create .venv when missing and install dynstack with its test extras into it.
PYTHON ?= python3.11
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: test demo bench clean clean-kernels

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

test: $(STAMP)
	$(PY) -m pytest -q

demo: $(STAMP)
	$(PY) -m dynstack demo --out out

bench: $(STAMP)
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 NUMBA_NUM_THREADS=1 \
	$(PY) benchmarks/run_all.py

clean: clean-kernels
	rm -rf $(VENV) out build src/*.egg-info

# numba's cache (cache=True) is keyed by each kernel's own source file: a kernel that
# calls one from another file (the compiled cycle calls the RED, task and solver
# kernels) keeps its stale compiled copy after that file changes. Run this after
# editing a kernel module.
clean-kernels:
	find src -name '*.nbi' -delete -o -name '*.nbc' -delete
