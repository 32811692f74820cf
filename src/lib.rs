pub mod expr;
pub mod smt;
