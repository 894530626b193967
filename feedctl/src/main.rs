//! feedctl's binary: everything is in the library ([`feedctl::run`]).

fn main() {
    std::process::exit(feedctl::run(std::env::args_os()));
}
