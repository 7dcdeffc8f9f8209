//! The subcommands' work, kept out of `main.rs` so that it stays a thin parser.

pub mod assets;
pub mod generate;
pub mod info;
pub mod snapshot;

/// What `support-graph` does with no arguments: until the viewer exists, say what it would open.
pub fn default_action() {
    println!(
        "support-graph: the viewer is not built yet; it would open the built-in sample \
         (generated rooms, seed 1). Try `support-graph --help`."
    );
}
