pub mod bench;
pub mod bench_record;
pub mod info;
pub mod record;
pub mod recover;
pub mod simulate;
pub mod theory;
pub mod verify;
