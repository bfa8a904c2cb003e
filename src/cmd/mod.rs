//! One module per subcommand.

pub mod compare;
pub mod generate;
pub mod model;
pub mod run;
pub mod simulate;
pub mod syllables;
pub mod visemes;
