//! Queries on a mesh: exact closest point over a BVH, generalized winding numbers, and the sign
//! policy that combines them into signed distance.

pub mod bvh;
pub mod closest_point_mesh;
pub mod closest_point_triangle;
#[doc(hidden)] // the packet kernel; public for the benches and tests, not an API
pub mod packet;
pub mod ray_triangle;
pub mod sign;
pub mod winding_number;

pub use bvh::MeshBvh;
pub use closest_point_mesh::{MeshClosest, QueryScratch, QueryStats, closest_point_mesh_brute};
pub use closest_point_triangle::{Feature, TriangleClosest, closest_point_triangle};
pub use sign::{BatchSignPath, MeshSdf, PseudoNormals, SignMethod, SignOptions};
pub use winding_number::{FastWinding, WINDING_LANES, solid_angle, winding_number_exact};
