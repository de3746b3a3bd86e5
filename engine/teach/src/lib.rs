//! # l2d2-teach: teaching a task
//!
//! The simulated teachers who draw and tele-operate ([`teacher`]), the aggregation of drawings
//! into demonstrations ([`aggregate`], with L2D2-A's geometric lifting in [`anchor`]), the methods that turn teaching data into a policy
//! ([`method`]), the training service the product and the reproduction share
//! ([`training`]), the scenes a teacher is shown and draws on ([`scenes`], with the synthetic
//! images of Section 4.1 in [`synthetic_scenes`]), teaching folders on disk ([`teaching`]) and
//! the engine's error type ([`error`]).

pub mod aggregate;
pub mod anchor;
pub mod error;
pub mod method;
pub mod scenes;
pub mod shift;
pub mod synthetic_scenes;
pub mod teacher;
pub mod teaching;
pub mod training;
