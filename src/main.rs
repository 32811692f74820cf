//! The `ctbt` command: a thin layer over the `ctbt` library.

mod cli;

/// See Cargo.toml: the analysis allocates millions of small terms.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() {
    std::process::exit(cli::run());
}
