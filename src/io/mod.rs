pub mod bag;
pub mod csv;
