//! JSON Schemas of the JSON channels (schema encoding `jsonschema`).

/// Schema name of the run description message (`/helfand/run`).
pub const RUN_SCHEMA_NAME: &str = "helfand.RunDescription";
/// JSON schema of the run description ([`crate::RunDescription`]), stored in every recording.
pub const RUN_SCHEMA: &str = r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "helfand run description",
  "type": "object",
  "properties": {
    "format": {"type": "string", "const": "helfand-recording"},
    "format_version": {"type": "integer"},
    "helfand_version": {"type": "string"},
    "n": {"type": "integer", "description": "number of disks"},
    "nu": {"type": "number", "description": "packing fraction N pi sigma^2 / (4 V)"},
    "lattice": {"type": "string", "enum": ["square", "triangular"]},
    "seed": {"type": "integer"},
    "rng": {"type": "string"},
    "box_size": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2},
    "sigma": {"type": "number"},
    "mass": {"type": "number"},
    "k_B_T": {"type": "number"},
    "sample_dt": {"type": ["number", "null"]},
    "equilibration_collisions": {"type": "integer"},
    "measure_collisions": {"type": ["integer", "null"]},
    "measure_time": {"type": ["number", "null"]},
    "record_equilibration": {"type": "boolean"},
    "snapshot_every": {"type": ["number", "null"]},
    "batch_size": {"type": "integer"},
    "enskog": {
      "type": "object",
      "properties": {
        "g2": {"type": "number"},
        "z": {"type": "number"},
        "collision_rate_per_disk": {"type": "number"},
        "mean_free_time": {"type": "number"},
        "diffusion": {"type": "number"},
        "shear_viscosity": {"type": "number"},
        "bulk_viscosity": {"type": "number"},
        "heat_conductivity": {"type": "number"}
      }
    }
  },
  "required": ["format", "format_version", "n", "nu", "seed", "box_size"]
}"##;

/// Schema name of the measurement message (`/helfand/measurement`).
pub const MEASUREMENT_SCHEMA_NAME: &str = "helfand.Measurement";
/// JSON schema of a measurement ([`crate::Measurement`]).
pub const MEASUREMENT_SCHEMA: &str = r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "helfand periodic measurement",
  "type": "object",
  "$defs": {
    "parts": {
      "type": "object",
      "properties": {
        "kinetic": {"type": "number", "description": "time integral of the kinetic rate since the measurement start"},
        "collisional": {"type": "number", "description": "sum of the collisional jumps since the measurement start"}
      }
    }
  },
  "properties": {
    "time": {"type": "number"},
    "collisions": {"type": "integer", "description": "collisions since the start of the run"},
    "measurement_collisions": {"type": "integer"},
    "kinetic_energy": {"type": "number"},
    "momentum": {"type": "object", "properties": {"x": {"type": "number"}, "y": {"type": "number"}}},
    "z_running": {"type": ["number", "null"]},
    "helfand": {
      "type": "object",
      "properties": {
        "shear_xy": {"$ref": "#/$defs/parts"},
        "shear_xx_yy": {"$ref": "#/$defs/parts"},
        "bulk_trace": {"$ref": "#/$defs/parts"},
        "heat_x": {"$ref": "#/$defs/parts"},
        "heat_y": {"$ref": "#/$defs/parts"}
      }
    }
  }
}"##;

/// Schema name of the run end message (`/helfand/run_end`).
pub const RUN_END_SCHEMA_NAME: &str = "helfand.RunEnd";
/// JSON schema of the run end ([`crate::RunEnd`]).
pub const RUN_END_SCHEMA: &str = r##"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "helfand run end",
  "type": "object",
  "properties": {
    "reason": {"type": "string", "enum": ["completed", "interrupted", "aborted", "recovered"]},
    "events": {"type": "integer"},
    "first_event": {"type": ["integer", "null"]},
    "end_event": {"type": ["integer", "null"]},
    "first_event_time": {"type": ["number", "null"]},
    "last_event_time": {"type": ["number", "null"]},
    "start_time": {"type": ["number", "null"]},
    "end_time": {"type": ["number", "null"]},
    "batches": {"type": "integer"},
    "snapshots": {"type": "integer"},
    "measurements": {"type": "integer"},
    "dv_inexact": {"type": "integer"}
  }
}"##;
