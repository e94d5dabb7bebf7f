//! Perspective cameras: from the glTF file, from CLI overrides, or framed automatically from the bounds.

use super::Bounds;
use glam::{Mat4, Vec3};

/// A pinhole camera looking from `eye` along `forward`, with +Y-ish `up` and a vertical field of view.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub name: String,
    pub eye: Vec3,
    /// Unit view direction.
    pub forward: Vec3,
    /// Unit up vector, orthogonal to `forward`.
    pub up: Vec3,
    /// Vertical field of view, radians.
    pub yfov: f32,
    pub znear: f32,
    pub zfar: f32,
}

/// Camera settings given on the command line; each replaces the chosen camera's value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CameraOverride {
    /// `--camera NAME|INDEX`: which of the file's cameras.
    pub select: Option<String>,
    pub eye: Option<Vec3>,
    pub target: Option<Vec3>,
    /// Degrees.
    pub fov_deg: Option<f32>,
}

impl Camera {
    /// A camera at `eye` looking at `target` with world +Y up (or +Z when looking straight along Y).
    pub fn look_at(name: &str, eye: Vec3, target: Vec3, yfov: f32, znear: f32, zfar: f32) -> Self {
        let forward = (target - eye).normalize();
        let world_up = if forward.y.abs() > 0.999 {
            Vec3::Z
        } else {
            Vec3::Y
        };
        let right = forward.cross(world_up).normalize();
        Self {
            name: name.into(),
            eye,
            forward,
            up: right.cross(forward),
            yfov,
            znear,
            zfar,
        }
    }

    /// World -> view (right-handed, looking down -Z).
    pub fn view(&self) -> Mat4 {
        Mat4::look_to_rh(self.eye, self.forward, self.up)
    }

    /// View -> Vulkan clip space: depth in [0, 1], +Y of the image downwards.
    pub fn projection(&self, aspect: f32) -> Mat4 {
        let mut p = Mat4::perspective_rh(self.yfov, aspect, self.znear, self.zfar);
        p.y_axis.y = -p.y_axis.y;
        p
    }

    /// Near and far planes that hold the whole scene seen from `eye`, keeping depth precision.
    pub fn fit_clip_planes(&mut self, bounds: &Bounds) {
        let reach = (bounds.center() - self.eye).length() + bounds.radius();
        self.zfar = reach * 1.01 + 1e-3;
        self.znear = (self.zfar * 1e-4).max(1e-4);
    }

    /// Applies command-line overrides: a new eye and/or target keep the other end of the view line.
    pub fn with_override(mut self, o: &CameraOverride, bounds: &Bounds) -> anyhow::Result<Self> {
        if o.eye.is_some() || o.target.is_some() {
            let eye = o.eye.unwrap_or(self.eye);
            let target = o.target.unwrap_or(
                self.eye + self.forward * (bounds.center() - self.eye).length().max(1e-3),
            );
            if (target - eye).try_normalize().is_none() {
                anyhow::bail!(
                    "the camera's eye and target are the same point {eye}: no view direction"
                );
            }
            let name = format!("{} (overridden)", self.name);
            self = Camera::look_at(&name, eye, target, self.yfov, self.znear, self.zfar);
        }
        if let Some(fov) = o.fov_deg {
            self.yfov = fov.to_radians();
        }
        self.fit_clip_planes(bounds);
        Ok(self)
    }
}

/// A camera that frames the whole scene: from the +Z side of the bounds, above and to the right, looking at the
/// centre, far enough that the bounding sphere fits a 45 degree vertical field of view.
pub fn auto_camera(bounds: &Bounds) -> Camera {
    let yfov = 45f32.to_radians();
    let radius = bounds.radius().max(1e-3);
    let distance = radius / (yfov * 0.5).sin();
    let dir = Vec3::new(0.35, 0.6, 1.0).normalize();
    let mut cam = Camera::look_at(
        "auto",
        bounds.center() + dir * distance,
        bounds.center(),
        yfov,
        0.01,
        1.0,
    );
    cam.fit_clip_planes(bounds);
    cam
}

/// The camera a render uses: `--camera NAME|INDEX` from the file, else the file's first camera, else
/// [`auto_camera`]; then the overrides. Errors name the cameras that exist.
pub fn choose_camera(
    cameras: &[Camera],
    o: &CameraOverride,
    bounds: &Bounds,
) -> anyhow::Result<Camera> {
    let base = match &o.select {
        Some(sel) => {
            let found = match sel.parse::<usize>() {
                Ok(i) => cameras.get(i),
                Err(_) => cameras.iter().find(|c| &c.name == sel),
            };
            let names: Vec<_> = cameras
                .iter()
                .enumerate()
                .map(|(i, c)| format!("{i}:{}", c.name))
                .collect();
            found.cloned().ok_or_else(|| {
                anyhow::anyhow!(
                    "--camera {sel}: no such camera (the scene has {})",
                    if names.is_empty() {
                        "none".into()
                    } else {
                        names.join(", ")
                    }
                )
            })?
        }
        None => cameras
            .first()
            .cloned()
            .unwrap_or_else(|| auto_camera(bounds)),
    };
    base.with_override(o, bounds)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_camera_sees_every_corner_of_the_bounds() {
        let b = Bounds {
            min: Vec3::new(-3.0, 0.0, -1.0),
            max: Vec3::new(5.0, 2.0, 4.0),
        };
        let cam = auto_camera(&b);
        let clip = cam.projection(1.0) * cam.view();
        for i in 0..8 {
            let c = Vec3::new(
                if i & 1 == 0 { b.min.x } else { b.max.x },
                if i & 2 == 0 { b.min.y } else { b.max.y },
                if i & 4 == 0 { b.min.z } else { b.max.z },
            );
            let p = clip * c.extend(1.0);
            let ndc = p.truncate() / p.w;
            assert!(
                p.w > 0.0 && ndc.x.abs() <= 1.0 && ndc.y.abs() <= 1.0,
                "corner {c} at ndc {ndc}"
            );
            assert!((0.0..=1.0).contains(&ndc.z), "corner {c} depth {}", ndc.z);
        }
    }

    #[test]
    fn projection_puts_world_up_at_the_top_of_the_image() {
        let cam = Camera::look_at("t", Vec3::ZERO, -Vec3::Z, 1.0, 0.1, 10.0);
        let p = cam.projection(1.0) * cam.view() * Vec3::new(0.0, 1.0, -5.0).extend(1.0);
        assert!(
            p.y / p.w < 0.0,
            "Vulkan NDC y is down: a point above the axis has negative y"
        );
    }

    #[test]
    fn camera_selection_by_name_index_and_error() {
        let b = Bounds {
            min: Vec3::splat(-1.0),
            max: Vec3::splat(1.0),
        };
        let cams = vec![
            Camera::look_at("a", Vec3::Z * 4.0, Vec3::ZERO, 0.8, 0.1, 10.0),
            Camera::look_at("b", Vec3::X * 4.0, Vec3::ZERO, 0.8, 0.1, 10.0),
        ];
        let pick = |s: &str| {
            choose_camera(
                &cams,
                &CameraOverride {
                    select: Some(s.into()),
                    ..Default::default()
                },
                &b,
            )
        };
        assert_eq!(pick("b").unwrap().eye, Vec3::X * 4.0);
        assert_eq!(pick("0").unwrap().eye, Vec3::Z * 4.0);
        let err = pick("c").unwrap_err().to_string();
        assert!(err.contains("0:a") && err.contains("1:b"), "{err}");
        assert_eq!(
            choose_camera(&[], &CameraOverride::default(), &b)
                .unwrap()
                .name,
            "auto"
        );
    }

    #[test]
    fn override_of_eye_keeps_looking_at_the_target() {
        let b = Bounds {
            min: Vec3::splat(-1.0),
            max: Vec3::splat(1.0),
        };
        let cam = auto_camera(&b)
            .with_override(
                &CameraOverride {
                    eye: Some(Vec3::new(0.0, 0.0, 5.0)),
                    target: Some(Vec3::ZERO),
                    fov_deg: Some(30.0),
                    select: None,
                },
                &b,
            )
            .unwrap();
        assert!((cam.forward - Vec3::new(0.0, 0.0, -1.0)).length() < 1e-6);
        assert!((cam.yfov - 30f32.to_radians()).abs() < 1e-6);
        assert!(cam.znear > 0.0 && cam.zfar > 6.0);
    }
}
