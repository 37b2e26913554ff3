//! Output formats: VTK PolyData (.vtp) and PVD time series, CSV tables and observables, checkpoints.
pub mod vtk;

pub mod checkpoint;
pub mod csv;
#[cfg(feature = "hdf5")]
pub mod hdf5;
pub mod observables;
pub mod pvd;
pub mod render;
pub mod vtp_read;
pub mod xdmf;
