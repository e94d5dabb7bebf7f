//! Lights given on the command line, for scenes that have none (or to add to them):
//! `--light point:X,Y,Z:INTENSITY[:R,G,B]`, `--light spot:X,Y,Z:DX,DY,DZ:INTENSITY:INNER_DEG,OUTER_DEG[:R,G,B]`
//! and `--sun DX,DY,DZ:ILLUMINANCE[:R,G,B]`. Units as in glTF: cd for point and spot, lux for the sun.
//! Errors say what is wrong with the value; the command line names the option and quotes the value.

use super::{Light, LightKind, MAX_COORDINATE};
use anyhow::{anyhow, bail, Result};
use glam::Vec3;

const LIGHT_FORMS: &str =
    "point:X,Y,Z:INTENSITY[:R,G,B] or spot:X,Y,Z:DX,DY,DZ:INTENSITY:INNER_DEG,OUTER_DEG[:R,G,B]";
const SUN_FORM: &str = "DX,DY,DZ:ILLUMINANCE[:R,G,B]";

/// A point or spot light from `--light`.
pub fn parse_light(s: &str) -> Result<Light> {
    let fields: Vec<&str> = s.split(':').collect();
    match fields.as_slice() {
        ["point", position, intensity, color @ ..] if color.len() <= 1 => {
            let mut light = new_light(s, LightKind::Point, intensity, color.first())?;
            light.position = point(position)?;
            Ok(light)
        }
        ["spot", position, direction, intensity, cones, color @ ..] if color.len() <= 1 => {
            let [inner, outer] = floats(cones, "cone angles")?;
            if !(0.0 <= inner && inner < outer && outer <= 90.0) {
                bail!("cone angles '{cones}' must satisfy 0 <= INNER_DEG < OUTER_DEG <= 90");
            }
            let kind = LightKind::Spot {
                inner_cone: inner.to_radians(),
                outer_cone: outer.to_radians(),
            };
            let mut light = new_light(s, kind, intensity, color.first())?;
            light.position = point(position)?;
            light.direction = unit_direction(direction)?;
            Ok(light)
        }
        _ => bail!("expected {LIGHT_FORMS}"),
    }
}

/// A directional light from `--sun`: the direction it travels in and its illuminance.
pub fn parse_sun(s: &str) -> Result<Light> {
    let fields: Vec<&str> = s.split(':').collect();
    match fields.as_slice() {
        [direction, illuminance, color @ ..] if color.len() <= 1 => {
            let mut light = new_light(s, LightKind::Directional, illuminance, color.first())?;
            light.direction = unit_direction(direction)?;
            Ok(light)
        }
        _ => bail!("expected {SUN_FORM}"),
    }
}

/// A light named after its argument, at the origin pointing down -Z, with intensity x colour.
fn new_light(arg: &str, kind: LightKind, intensity: &str, color: Option<&&str>) -> Result<Light> {
    let [intensity] = floats(intensity, "intensity")?;
    let color = match color {
        Some(c) => Vec3::from(floats(c, "colour")?),
        None => Vec3::ONE,
    };
    if intensity < 0.0 || color.min_element() < 0.0 {
        bail!("intensity and colour must not be negative");
    }
    Ok(Light {
        name: arg.into(),
        kind,
        position: Vec3::ZERO,
        direction: Vec3::NEG_Z,
        intensity: color * intensity,
        range: None,
    })
}

fn point(s: &str) -> Result<Vec3> {
    let p = Vec3::from(floats(s, "position")?);
    if p.abs().max_element() > MAX_COORDINATE {
        bail!("position '{s}' lies beyond +-{MAX_COORDINATE:e}");
    }
    Ok(p)
}

fn unit_direction(s: &str) -> Result<Vec3> {
    Vec3::from(floats(s, "direction")?)
        .try_normalize()
        .ok_or_else(|| anyhow!("direction '{s}' is zero"))
}

/// Exactly N comma-separated finite numbers.
fn floats<const N: usize>(s: &str, what: &str) -> Result<[f32; N]> {
    let values = s
        .split(',')
        .map(|v| v.trim().parse::<f32>().ok().filter(|v| v.is_finite()))
        .collect::<Option<Vec<f32>>>()
        .ok_or_else(|| anyhow!("{what} '{s}' is not {N} finite number(s)"))?;
    values
        .try_into()
        .map_err(|_| anyhow!("{what} '{s}' is not {N} comma-separated number(s)"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn point_light_with_and_without_colour() {
        let l = parse_light("point:0,1.8,0:8").unwrap();
        assert_eq!(
            (l.kind, l.position, l.intensity, l.range),
            (
                LightKind::Point,
                Vec3::new(0.0, 1.8, 0.0),
                Vec3::splat(8.0),
                None
            )
        );
        let l = parse_light("point:1,2,3:2:1,0.5,0").unwrap();
        assert_eq!(l.intensity, Vec3::new(2.0, 1.0, 0.0));
        assert_eq!(l.name, "point:1,2,3:2:1,0.5,0");
    }

    #[test]
    fn spot_light_normalises_its_direction_and_converts_cones_to_radians() {
        let l = parse_light("spot:0,2,0:0,-2,0:10:15,30").unwrap();
        assert_eq!(l.direction, Vec3::NEG_Y);
        let LightKind::Spot {
            inner_cone,
            outer_cone,
        } = l.kind
        else {
            panic!("{:?}", l.kind)
        };
        assert!(
            (inner_cone - 15f32.to_radians()).abs() < 1e-6
                && (outer_cone - 30f32.to_radians()).abs() < 1e-6
        );
        assert_eq!(
            parse_light("spot:0,2,0:0,-1,0:10:15,30:0,1,0")
                .unwrap()
                .intensity,
            Vec3::new(0.0, 10.0, 0.0)
        );
    }

    #[test]
    fn sun_is_a_normalised_directional_light() {
        let l = parse_sun("0,-3,4:100").unwrap();
        assert_eq!(l.kind, LightKind::Directional);
        assert!((l.direction - Vec3::new(0.0, -0.6, 0.8)).length() < 1e-6);
        assert_eq!(l.intensity, Vec3::splat(100.0));
        assert_eq!(
            parse_sun("0,-1,0:2:0.5,0.5,1").unwrap().intensity,
            Vec3::new(1.0, 1.0, 2.0)
        );
    }

    #[test]
    fn bad_arguments_are_quoted_with_the_reason() {
        let err = |r: Result<Light>| r.unwrap_err().to_string();
        for (arg, reason) in [
            ("point:0,1:8", "position '0,1' is not 3"),
            ("point:0,1,0:NaN", "intensity 'NaN' is not 1 finite"),
            ("point:0,1,0:-1", "must not be negative"),
            ("point:0,1,0:1:1,-1,1", "must not be negative"),
            ("point:0,1,0:x", "intensity 'x'"),
            ("area:0,0,0:1", "expected point:"),
            ("point:0,1,0:1:1,1,1:extra", "expected point:"),
            ("spot:0,1,0:0,0,0:1:10,20", "direction '0,0,0' is zero"),
            ("spot:0,1,0:0,-1,0:1:30,20", "INNER_DEG < OUTER_DEG"),
            ("point:0,1e30,0:1", "beyond"),
        ] {
            let e = err(parse_light(arg));
            assert!(e.contains(reason), "{arg}: {e}");
        }
        for (arg, reason) in [
            ("0,0,0:1", "direction '0,0,0' is zero"),
            ("0,-1,0", "expected DX,DY,DZ"),
            ("0,-1,0:inf", "not 1 finite"),
        ] {
            let e = err(parse_sun(arg));
            assert!(e.contains(reason), "{arg}: {e}");
        }
    }
}
