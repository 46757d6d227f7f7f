//! The integration tests: one test binary (each file a module), so the crate is linked once.
//! Modules that use the shared corpus find it through `common::corpus_dir`.

mod bake_dense;
mod bake_sparse;
mod cli_bake_query;
mod cli_front_door;
mod cli_info;
mod common;
mod corpus_load;
mod data_meshes;
mod determinism;
mod fuzz_loaders;
mod gltf_features;
mod gltf_transforms;
mod grid_io;
mod hard_cli;
mod hard_geometry;
mod hard_march;
mod hostile_cli;
mod march_dda;
mod march_sphere_trace;
mod measure_chain;
mod measure_cli;
mod measure_convergence;
mod measure_samples;
mod mesh_errors;
mod mesh_stl_ply;
mod prop_kernels;
mod query_closest;
mod query_sign;
mod render_cli;
mod render_frame;
mod render_seed_examples;
mod sdf_scenes;
