pub mod bench;
pub mod simulate;
pub mod theory;
