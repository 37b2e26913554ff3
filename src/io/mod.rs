//! Output formats: VTK PolyData (.vtp) and PVD time series, CSV.
pub mod checkpoint;
pub mod observables;
pub mod vtk;
