//! One module per command (a command's parts are its children: `simulate/` holds `--resume`,
//! the limits and the live view, `bench/` the recording benchmark, `sweep/` `reproduce`).
//! Commands never import each other: what two need is in [`crate::shared`].

pub mod analyse;
pub mod bench;
pub mod eos;
pub mod fit;
pub mod info;
pub mod plot;
pub mod recover;
pub mod report;
pub mod simulate;
pub mod structure;
pub mod sweep;
pub mod theory;
pub mod verify;
pub mod view;
