# fibregrasp — the two newcomer commands are `make demo` and `make test`.
# Both install what they need on a fresh Debian machine when it is missing.

SHELL := /bin/bash
CARGO ?= cargo
# Debian packages the build and the tests need.
APT_PACKAGES := pkg-config libaravis-dev libusb-1.0-0-dev aravis-tools
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

.PHONY: all deps build test demo bench fmt clippy install fuzz fuzz-seeds

all: build

## Install missing Debian packages (only those missing; nothing when all are present).
deps:
	@missing=""; for p in $(APT_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing:$$missing"; \
	  $(SUDO) apt-get update -qq && DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -qq $$missing; \
	fi

build: deps
	$(CARGO) build --release

## Run the whole test suite.
test: deps
	$(CARGO) test --all-targets
	$(CARGO) test --doc

## Run the service on its built-in demo (no camera needed).
demo: deps
	$(CARGO) run --release -- serve

bench: deps
	$(CARGO) bench

fmt:
	$(CARGO) fmt --all

## Fuzz every target for FUZZ_SECONDS each (installs cargo-fuzz when missing).
FUZZ_SECONDS ?= 120
fuzz: deps
	bash fuzz/run.sh $(FUZZ_SECONDS)

## Rewrite the fuzz targets' committed seed corpora.
fuzz-seeds:
	$(CARGO) run --example fuzz_seeds -- fuzz/corpus
