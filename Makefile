# Two commands do all the set-up on a fresh machine: `make test` and `make demo`.
# Both create the venv when missing and install dynstack with its test extras into it.
# PYTHON: the interpreter that makes the venv (3.11 to 3.13; default python3.11);
# VENV: its folder (default .venv). One venv per Python version, e.g.
#     make test PYTHON=python3.13 VENV=.venv-py3.13
PYTHON ?= python3.11
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# The interpreter's own path; a pyenv shim (python3.13) runs only the versions pyenv has
# selected, so when PYTHON does not run as it is, pyenv is asked which installed version
# provides it.
PYTHON_PATH = $(PYTHON) -c 'import sys; print(sys.executable)' 2>/dev/null \
	|| PYENV_VERSION=$$(pyenv whence $(PYTHON) 2>/dev/null | tail -n 1) \
	   $(PYTHON) -c 'import sys; print(sys.executable)' 2>/dev/null

.PHONY: test demo bench clean clean-kernels

$(STAMP): pyproject.toml
	test -x $(PY) || { python=$$($(PYTHON_PATH)) \
	    || { echo "$(PYTHON) does not run, nor through pyenv" >&2; exit 1; }; \
	  "$$python" -m venv $(VENV); }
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
