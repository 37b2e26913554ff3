//! Output formats: VTK PolyData (.vtp) and PVD time series, CSV.
pub mod vtk;
