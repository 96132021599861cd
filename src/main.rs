//! The `fibregrasp` command line: thin; the work is in the library.

mod cli;

fn main() {
    std::process::exit(cli::run());
}
