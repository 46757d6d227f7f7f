//! [`Field`]: what a render marches (an analytic field or a grid), with the defaults that follow
//! from it (a framing view, march tolerances, the normal offset).

use glam::Vec3;

use crate::aabb::Aabb;
use crate::bake::bake_field;
use crate::error::{Error, Result};
use crate::grid::GridSpec;
use crate::march::{MarchConfig, MarchGrid, Marcher, Method};
use crate::sdf::Sdf;
use crate::sdf::scenes::SceneView;

/// A field to render.
pub enum Field {
    /// An analytic field (a named scene or any composition), with the view that frames it when
    /// it has one.
    Analytic {
        /// The field.
        sdf: Box<dyn Sdf>,
        /// A view that frames it.
        view: Option<SceneView>,
    },
    /// Samples on a grid: a [`crate::grid::DenseGrid`] today, any [`MarchGrid`] (a sparse
    /// narrow-band grid) tomorrow.
    Grid(Box<dyn MarchGrid>),
}

impl Field {
    /// The field as an [`Sdf`].
    #[must_use]
    pub fn sdf(&self) -> &dyn Sdf {
        match self {
            Field::Analytic { sdf, .. } => sdf.as_ref(),
            Field::Grid(g) => g.as_ref(),
        }
    }

    /// The field bound to a marching method. DDA needs samples: asking it of an analytic field
    /// is an error (bake it first with [`Field::baked`]).
    pub fn marcher(&self, method: Method) -> Result<Marcher<'_>> {
        Ok(match (method, self) {
            (Method::Sphere, Field::Grid(g)) => Marcher::SphereGrid(g.as_ref()),
            (Method::Enhanced, Field::Grid(g)) => Marcher::EnhancedGrid(g.as_ref()),
            (Method::Sphere, f) => Marcher::Sphere(f.sdf()),
            (Method::Enhanced, f) => Marcher::Enhanced(f.sdf()),
            (Method::Dda, Field::Grid(g)) => Marcher::Dda(g.as_ref()),
            (Method::Dda, Field::Analytic { .. }) => {
                return Err(Error::InvalidArgument(
                    "the dda method marches grid samples; this field is analytic (bake it first)"
                        .into(),
                ));
            }
        })
    }

    /// The field's bounds.
    #[must_use]
    pub fn bounds(&self) -> Option<Aabb> {
        self.sdf().bounds()
    }

    /// Voxel size for a grid.
    #[must_use]
    pub fn voxel_size(&self) -> Option<f32> {
        match self {
            Field::Grid(g) => Some(g.spec().voxel_size),
            Field::Analytic { .. } => None,
        }
    }

    /// An analytic field baked into a dense grid with `res` samples along its longest axis and
    /// two voxels of padding (the grid then encloses the surface, as [`crate::grid::DenseGrid`]
    /// needs). A grid is returned as is. Fails for an unbounded field.
    pub fn baked(self, res: u32) -> Result<Field> {
        let Some(spec) = self.bake_spec(res)? else {
            return Ok(self);
        };
        Ok(match self {
            Field::Analytic { sdf, .. } => {
                Field::Grid(Box::new(bake_field(sdf.as_ref(), &spec, None)))
            }
            grid => grid,
        })
    }

    /// The grid [`Field::baked`] would allocate for `res` (`None` for a grid, which is not
    /// baked again), so that callers can check its size before baking. Fails for an unbounded
    /// field or an invalid `res`.
    pub fn bake_spec(&self, res: u32) -> Result<Option<GridSpec>> {
        match self {
            Field::Grid(_) => Ok(None),
            Field::Analytic { sdf, .. } => {
                let b = sdf.bounds().ok_or_else(|| {
                    Error::InvalidArgument(
                        "the field is unbounded (e.g. an infinite plane) and cannot be baked into a grid"
                            .into(),
                    )
                })?;
                Ok(Some(GridSpec::from_bounds_res(b, res, 2.0)?))
            }
        }
    }

    /// A length scale of the field: a quarter of its bounds' diagonal, or 1 when unbounded.
    #[must_use]
    pub fn scale(&self) -> f32 {
        match self.bounds() {
            Some(b) if !b.is_empty() && b.diagonal() > 0.0 => 0.25 * b.diagonal(),
            _ => 1.0,
        }
    }

    /// The scene's own view, or one that frames the bounds from the front (`+z`, see
    /// [`framing_view`]), a little above and to the side, with a 40 degree field of view. `None` for an unbounded field without a
    /// view.
    #[must_use]
    pub fn default_view(&self) -> Option<SceneView> {
        if let Field::Analytic { view: Some(v), .. } = self {
            return Some(*v);
        }
        self.bounds().map(framing_view)
    }

    /// March settings for a view from `eye`: `eps` one ten-thousandth of the bounds' diagonal
    /// (the seed's `1e-3` for an unbounded field), `far` past the farthest corner of the bounds
    /// (50, the seed's, when unbounded), 256 steps, clipping to the bounds.
    #[must_use]
    pub fn march_config(&self, eye: Vec3) -> MarchConfig {
        match self.bounds() {
            Some(b) if !b.is_empty() => MarchConfig {
                eps: (1e-4 * b.diagonal()).max(f32::MIN_POSITIVE),
                far: (b.max_distance(eye) * 1.01).max(1e-3),
                ..MarchConfig::default()
            },
            _ => MarchConfig::default(),
        }
    }

    /// Offset for tetrahedron normals: half a voxel on a grid (averages the trilinear gradient
    /// over neighbouring cells), `1e-3` of the scale for an analytic field.
    #[must_use]
    pub fn normal_h(&self) -> f32 {
        match self.voxel_size() {
            Some(h) => 0.5 * h,
            None => 1e-3 * self.scale(),
        }
    }
}

/// A view that frames `b` from the front (`+z`, looking down `-z` with `+y` up), a little above
/// and to the right, with a 40 degree field of view: the default camera for anything without a
/// view of its own.
///
/// Front is `+z` because glTF says so ("the front of a glTF asset faces +Z", glTF 2.0 spec,
/// section 3.4) and the classic `y`-up scans face that way as their authors oriented them (the
/// Stanford bunny and armadillo in the corpus look at `+z`; from `-z` they showed their backs).
/// A mesh modelled `z`-up (the corpus horse) has no front this rule can find: pass `--eye`.
#[must_use]
pub fn framing_view(b: Aabb) -> SceneView {
    let fov = 40.0f32;
    let radius = 0.5 * b.diagonal();
    let dist = radius / (0.5 * fov.to_radians()).sin() * 1.05;
    let dir = Vec3::new(0.35, 0.3, 1.0).normalize();
    SceneView {
        eye: b.center() + dir * dist,
        target: b.center(),
        up: Vec3::Y,
        fov_degrees: fov,
    }
}
