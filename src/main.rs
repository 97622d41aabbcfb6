//! `embrace`: parses the command line and hands over to the library.

fn main() {
    std::process::exit(embrace::cli::main());
}
