//! The wire contract of the ConvCAO swarm.
//!
//! Every message the processes exchange lives here, grouped by the direction of the link that carries it
//! ([`messages`]), together with the Zenoh key expressions of a run ([`keys`]), the one codec that turns
//! messages into bytes and back ([`encode`] / [`decode`]), and the small geometry types every crate shares
//! ([`geometry`], [`area`]).
//!
//! Nothing here does I/O. A payload from the network is untrusted: [`decode`] rejects anything that does not
//! decode, carries another protocol version or message kind, is oversized, or holds NaN/∞ or out-of-range
//! values, with a typed [`DecodeError`], and never panics.

pub mod area;
pub mod camera;
pub mod classes;
pub mod codec;
pub mod geometry;
pub mod keys;
pub mod messages;
pub mod refusals;
pub mod validate;

pub use area::{AreaError, OperationalArea, paper_area, paper_areas};
pub use classes::ClassId;
pub use codec::{DecodeError, Message, MessageKind, PROTOCOL_VERSION, decode, encode};
pub use geometry::{MonitorPose, Point3, UavId, wrap_angle};
pub use refusals::Refusals;
pub use validate::{Validate, ValidationError};
