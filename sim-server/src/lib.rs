//! The embedded city simulator of the ConvCAO swarm.
//!
//! - [`city`]: the seeded procedural city and the three operational areas;
//! - [`traffic`], [`objects`]: vehicles, pedestrians and parked cars;
//! - [`dynamics`], [`world`]: multirotors at fixed altitudes, collisions, the clock;
//! - [`camera`], [`render`], [`solid`]: pinhole cameras and the CPU rasteriser (RGB, depth, object ids);
//! - [`truth`]: ground truth for evaluation only; [`census`]: the objects of interest per area; [`map`], [`image_io`]: pictures;
//! - [`lockstep`]: the simulator's side of the swarm's lockstep, as a state machine (no Zenoh);
//!   [`service`] runs it on Zenoh; [`config`]: its sections of the run's file.

pub mod camera;
pub mod census;
pub mod city;
pub mod config;
pub mod dataset;
pub mod dynamics;
pub mod frames;
pub mod image_io;
pub mod lockstep;
pub mod map;
pub mod objects;
pub mod render;
pub mod service;
pub mod solid;
pub mod traffic;
pub mod truth;
pub mod world;
