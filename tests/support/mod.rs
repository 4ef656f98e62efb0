//! Code shared by integration tests.

pub mod pipeline;
