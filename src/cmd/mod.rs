//! One module per subcommand. Each has an `Args` (clap) and a `run`.

pub mod bench;
pub mod cat;
pub mod convert;
pub mod decode;
pub mod encode;
pub mod from_paths;
pub mod info;
pub mod plan;
pub mod plan_graph;
pub mod render;
pub mod send;
pub mod to_paths;
pub mod verify;
