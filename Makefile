# fibregrasp — the two newcomer commands are `make demo` and `make test`.
# Both install what they need on a fresh Debian machine when it is missing.

SHELL := /bin/bash
CARGO ?= cargo
# Debian packages the build and the tests need.
APT_PACKAGES := pkg-config libaravis-dev libusb-1.0-0-dev aravis-tools chromium chromium-driver
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

.PHONY: all deps build test explore demo bench fmt clippy install install-files install-check fuzz fuzz-seeds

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
	$(MAKE) --no-print-directory install-check

## Explore the property tests with EXPLORE cases each (default 10000) from a new
## seed (FIBREGRASP_SEED=N repeats one run's); FILTER narrows them to matching tests
## (default: every library test, and the analysis properties and reasons of the
## integration tests). `make test` runs the same properties from a fixed seed. A
## failure found is appended to its file in tests/proptest-regressions/: commit
## that line to keep the case for every later `make test`.
EXPLORE ?= 10000
FILTER ?=
explore: deps
	FIBREGRASP_EXPLORE=$(EXPLORE) $(CARGO) test --lib -- $(FILTER)
	FIBREGRASP_EXPLORE=$(EXPLORE) $(CARGO) test --test integration -- $(or $(FILTER),analysis::properties analysis::reasons)

## Run the service on its built-in demo (no camera needed): the simulated camera
## through the real pipeline on 127.0.0.1:7878. Try `fibregrasp query subscribe`.
demo: deps
	$(CARGO) run --release -- serve --config config/demo.toml

bench: deps
	$(CARGO) bench

fmt:
	$(CARGO) fmt --all

## Lint every target, with and without the GigE camera support.
clippy: deps
	$(CARGO) clippy --all-targets
	$(CARGO) clippy --all-targets --no-default-features

## Install the service: binary, configuration (kept if present), systemd unit, its user,
## manual pages, shell completions (bash, zsh, fish) and the book (docs/).
## `make install DESTDIR=/some/staging/dir` stages the files only (no root needed);
## PREFIX, SYSCONFDIR and UNITDIR move them, and the unit is rewritten to match.
PREFIX ?= /usr/local
SYSCONFDIR ?= /etc
UNITDIR ?= /etc/systemd/system
# The binary installed (`install-check` stages the test build's).
BIN ?= target/release/fibregrasp
# Staging into DESTDIR writes only below it: no sudo.
INSTALL_SUDO = $(if $(DESTDIR),,$(SUDO))
install: build
	$(MAKE) --no-print-directory install-files
	@if [ -z "$(DESTDIR)" ]; then \
	  id -u fibregrasp >/dev/null 2>&1 || $(SUDO) useradd --system --no-create-home \
	    --home-dir /nonexistent --shell /usr/sbin/nologin fibregrasp; \
	  if [ -d /run/systemd/system ]; then $(SUDO) systemctl daemon-reload; fi; \
	  echo "installed; start with: sudo systemctl enable --now fibregrasp"; \
	fi

## The files of `make install`, under DESTDIR when set, without building.
install-files:
	@test -x $(BIN) || { echo "$(BIN) is not built (make build)"; exit 1; }
	$(INSTALL_SUDO) install -D -m 0755 $(BIN) $(DESTDIR)$(PREFIX)/bin/fibregrasp
	@if [ -e $(DESTDIR)$(SYSCONFDIR)/fibregrasp/fibregrasp.toml ]; then \
	  echo "keeping $(DESTDIR)$(SYSCONFDIR)/fibregrasp/fibregrasp.toml"; \
	else \
	  $(INSTALL_SUDO) install -D -m 0644 config/fibregrasp.toml $(DESTDIR)$(SYSCONFDIR)/fibregrasp/fibregrasp.toml; \
	fi
	$(INSTALL_SUDO) install -D -m 0644 config/demo.toml $(DESTDIR)$(PREFIX)/share/fibregrasp/demo.toml
	$(INSTALL_SUDO) install -D -m 0644 README.md $(DESTDIR)$(PREFIX)/share/doc/fibregrasp/README.md
	@for f in $$(cd docs && find . -type f \( -name '*.md' -o -name '*.png' -o -name '*.json' \) | sort); do \
	  $(INSTALL_SUDO) install -D -m 0644 docs/$$f $(DESTDIR)$(PREFIX)/share/doc/fibregrasp/docs/$${f#./} || exit 1; \
	done
	@made=$$(mktemp -d) && \
	$(BIN) man --dir $$made/man1 && \
	$(BIN) completions bash > $$made/fibregrasp.bash && \
	$(BIN) completions zsh > $$made/_fibregrasp && \
	$(BIN) completions fish > $$made/fibregrasp.fish && \
	for page in $$made/man1/*.1; do \
	  $(INSTALL_SUDO) install -D -m 0644 $$page $(DESTDIR)$(PREFIX)/share/man/man1/$${page##*/} || exit 1; \
	done && \
	$(INSTALL_SUDO) install -D -m 0644 $$made/fibregrasp.bash $(DESTDIR)$(PREFIX)/share/bash-completion/completions/fibregrasp && \
	$(INSTALL_SUDO) install -D -m 0644 $$made/_fibregrasp $(DESTDIR)$(PREFIX)/share/zsh/site-functions/_fibregrasp && \
	$(INSTALL_SUDO) install -D -m 0644 $$made/fibregrasp.fish $(DESTDIR)$(PREFIX)/share/fish/vendor_completions.d/fibregrasp.fish; \
	status=$$?; rm -rf $$made; exit $$status
	@unit=$$(mktemp) && \
	sed -e 's|/usr/local/bin/|$(PREFIX)/bin/|' -e 's|/usr/local/share/|$(PREFIX)/share/|' \
	    -e 's|/etc/fibregrasp|$(SYSCONFDIR)/fibregrasp|g' systemd/fibregrasp.service > $$unit && \
	$(INSTALL_SUDO) install -D -m 0644 $$unit $(DESTDIR)$(UNITDIR)/fibregrasp.service; \
	status=$$?; rm -f $$unit; exit $$status

## Stage `make install` into scratch directories (default and moved paths) with the
## test build's binary, and check that the binary, configuration and unit land
## where the unit expects them. Part of `make test`.
install-check:
	bash .ci/check-install.sh

## Fuzz every target for FUZZ_SECONDS each (installs cargo-fuzz when missing).
FUZZ_SECONDS ?= 120
fuzz: deps
	bash fuzz/run.sh $(FUZZ_SECONDS)

## Rewrite the fuzz targets' committed seed corpora.
fuzz-seeds:
	$(CARGO) run --example fuzz_seeds -- fuzz/corpus
