//! The `ctbt` command: a thin layer over the `ctbt` library.

mod cli;

fn main() {
    std::process::exit(cli::run());
}
