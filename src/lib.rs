//! # hemobim
//!
//! Boundary integral simulation of red blood cells, capsules, vesicles, drops, rigid particles and
//! lipid-coated microbubbles in Stokes flow, in free space or a triply periodic box with meshed walls.
//!
//! Conventions (DESIGN.md section 3): the outward unit normal `n`; the mean curvature `H = (1/2) div_S n`,
//! positive on a sphere (`H = 1/R`); the traction jump `Delta f = (sigma_out - sigma_in) . n`, so that the
//! membrane force density on the fluid is `f_m = -Delta f`.

pub mod bim;
pub mod cli;
pub mod config;
pub mod io;
pub mod mechanics;
pub mod mesh;
pub mod parallel;
pub mod scene;
pub mod validate;
