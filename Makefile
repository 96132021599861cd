# fibregrasp — the two newcomer commands are `make demo` and `make test`.
# Both install what they need on a fresh Debian machine when it is missing.

SHELL := /bin/bash
CARGO ?= cargo
# Debian packages the build and the tests need.
APT_PACKAGES := pkg-config libaravis-dev libusb-1.0-0-dev aravis-tools chromium chromium-driver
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

## Run the service on its built-in demo (no camera needed): the simulated camera
## through the real pipeline on 127.0.0.1:7878. Try `fibregrasp query subscribe`.
demo: deps
	$(CARGO) run --release -- serve --config config/demo.toml

bench: deps
	$(CARGO) bench

fmt:
	$(CARGO) fmt --all

## Install the service: binary, configuration (kept if present), systemd unit, its user.
## `make install DESTDIR=/some/staging/dir` stages the files only.
PREFIX ?= /usr/local
SYSCONFDIR ?= /etc
UNITDIR ?= /etc/systemd/system
install: build
	$(SUDO) install -D -m 0755 target/release/fibregrasp $(DESTDIR)$(PREFIX)/bin/fibregrasp
	@if [ -e $(DESTDIR)$(SYSCONFDIR)/fibregrasp/fibregrasp.toml ]; then \
	  echo "keeping $(DESTDIR)$(SYSCONFDIR)/fibregrasp/fibregrasp.toml"; \
	else \
	  $(SUDO) install -D -m 0644 config/fibregrasp.toml $(DESTDIR)$(SYSCONFDIR)/fibregrasp/fibregrasp.toml; \
	fi
	$(SUDO) install -D -m 0644 config/demo.toml $(DESTDIR)$(PREFIX)/share/fibregrasp/demo.toml
	$(SUDO) install -D -m 0644 README.md $(DESTDIR)$(PREFIX)/share/doc/fibregrasp/README.md
	sed -e 's|/usr/local/bin/|$(PREFIX)/bin/|' -e 's|/usr/local/share/|$(PREFIX)/share/|' \
	    -e 's|/etc/fibregrasp|$(SYSCONFDIR)/fibregrasp|g' systemd/fibregrasp.service > target/fibregrasp.service
	$(SUDO) install -D -m 0644 target/fibregrasp.service $(DESTDIR)$(UNITDIR)/fibregrasp.service
	@if [ -z "$(DESTDIR)" ]; then \
	  id -u fibregrasp >/dev/null 2>&1 || $(SUDO) useradd --system --no-create-home \
	    --home-dir /nonexistent --shell /usr/sbin/nologin fibregrasp; \
	  if [ -d /run/systemd/system ]; then $(SUDO) systemctl daemon-reload; fi; \
	  echo "installed; start with: sudo systemctl enable --now fibregrasp"; \
	fi

## Fuzz every target for FUZZ_SECONDS each (installs cargo-fuzz when missing).
FUZZ_SECONDS ?= 120
fuzz: deps
	bash fuzz/run.sh $(FUZZ_SECONDS)

## Rewrite the fuzz targets' committed seed corpora.
fuzz-seeds:
	$(CARGO) run --example fuzz_seeds -- fuzz/corpus
