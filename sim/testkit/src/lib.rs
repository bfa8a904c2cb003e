//! What `sim`'s integration tests and examples share, as a crate of its own instead of a
//! source file compiled into each of them through `#[path]` (the same arrangement as
//! `lipcore-testkit`). Unpublished; a dev-dependency of `sim`.

#![deny(missing_docs)]

pub mod speech;
