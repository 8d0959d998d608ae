//! The brake-corner mesh generator: a representative A-class front brake (ventilated or
//! solid disc with hat and bolt holes, two linings on backplates with abutment ears, a
//! cup piston, a floating caliper with bore, bridge, fingers and guide-pin bosses, an
//! anchor bracket with two arms, and two guide pins), all of 8-node hexahedra, with the
//! named node sets and surfaces the case format refers to.
//!
//! Frame (DESIGN.md): z is the disc axis, pointing outboard from the piston side; the
//! caliper sits at +y, so at the caliper X = x is tangential, Y = y radial, Z = z axial.
//! The disc turns about +z, its surface moves in -X under the pads: the leading edge of
//! each pad is at +X, the trailing edge at -X. Guide pin 1 and bushing centre 1 are on the
//! leading side.
//!
//! Every dimension is a field of [`BrakeGeometry`] (metres, radians); the paper gives none
//! of them, so the defaults are representative values, chosen so that the static brake
//! torque at 8 bar is about 147 N m (see [`BrakeGeometry::static_torque`]).

use super::build::{
    extrude, hole_points, join_levels, levels, merge_coincident_nodes, rect_loop, square_loop, Quad2, Tag, P2,
};
use super::{quality, too_many_nodes, ElementKind, PartMesh, Point, NODE_LIMIT};
use std::f64::consts::{FRAC_PI_2, PI};

/// How finely the generator divides the brake: a named level or a number that scales every
/// division count (1.0 is the default; element edges shrink as 1 / refinement).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum Refinement {
    Level(RefinementLevel),
    Scale(f64),
}

/// Named refinement levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RefinementLevel {
    /// Scale 0.6: quick looks and tests.
    Coarse,
    /// Scale 1.0: interactive runs, about 5,000-15,000 nodes.
    Default,
    /// Scale 2.35: near the paper's 81,339 nodes.
    Fine,
}

impl Refinement {
    /// The scale factor on division counts.
    pub fn scale(self) -> f64 {
        match self {
            Refinement::Level(RefinementLevel::Coarse) => 0.6,
            Refinement::Level(RefinementLevel::Default) => 1.0,
            Refinement::Level(RefinementLevel::Fine) => 2.35,
            Refinement::Scale(s) => s,
        }
    }
}

impl Default for Refinement {
    fn default() -> Self {
        Refinement::Level(RefinementLevel::Default)
    }
}

/// Dimensions of the brake corner, metres and radians. Defaults are a representative
/// A-class front brake (the paper publishes no geometry); the case file restates each.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BrakeGeometry {
    /// Mesh density; default "default".
    pub refinement: Refinement,
    /// Target element edge at refinement 1, m. Default 0.008.
    pub element_size: f64,
    /// Hexahedron formulation, C3D8I (default) or C3D8.
    pub element: ElementKind,

    /// Disc outer radius, m. Default 0.138 (276 mm disc).
    pub disc_outer_radius: f64,
    /// Inner radius of the friction ring, where the hat wall joins it, m. Default 0.080.
    pub disc_inner_radius: f64,
    /// Friction ring thickness, m. Default 0.022.
    pub disc_thickness: f64,
    /// Ventilated disc (two cheeks joined by radial vanes) or solid. Default true.
    pub ventilated: bool,
    /// Thickness of each cheek of a ventilated disc, m; also the depth over which the hat
    /// wall joins the outboard face of the ring. Default 0.0065.
    pub cheek_thickness: f64,
    /// Number of radial vanes of a ventilated disc. Default 40.
    pub vane_count: usize,
    /// Axial offset of the hat's mounting face from the outboard friction face, m.
    /// Default 0.040.
    pub hat_height: f64,
    /// Hat wall thickness, m. Default 0.005.
    pub hat_wall_thickness: f64,
    /// Thickness of the hat top (mounting flange), m. Default 0.007.
    pub hat_top_thickness: f64,
    /// Centre bore radius, m. Default 0.0335.
    pub centre_bore_radius: f64,
    /// Bolt circle radius, m. Default 0.056 (5 x 112 mm).
    pub bolt_circle_radius: f64,
    /// Bolt hole radius, m. Default 0.0075.
    pub bolt_hole_radius: f64,
    /// Number of bolt holes. Default 5.
    pub bolt_count: usize,

    /// Lining inner radius, m. Default 0.086.
    pub pad_inner_radius: f64,
    /// Lining outer radius, m. Default 0.131 (with the inner radius, r_eff = 0.110 m).
    pub pad_outer_radius: f64,
    /// Angle the lining spans about the disc axis, rad. Default 1.0.
    pub pad_arc: f64,
    /// Lining thickness, m. Default 0.010.
    pub lining_thickness: f64,
    /// Backplate thickness, m. Default 0.0055.
    pub backplate_thickness: f64,
    /// Margin of the backplate beyond the lining, radially and along the arc, m.
    /// Default 0.003.
    pub backplate_margin: f64,
    /// Inner radius of the band the abutment ears span where they leave the backplate, m.
    /// Default 0.100.
    pub ear_inner_radius: f64,
    /// Outer radius of that band, m. Default 0.122.
    pub ear_outer_radius: f64,
    /// |x| of the ear tips, which face the anchor arms, m. Default 0.0675.
    pub ear_tip_x: f64,

    /// Piston outer radius, m. Default 0.0285 (57 mm piston).
    pub piston_radius: f64,
    /// Piston wall thickness, m. Default 0.0045.
    pub piston_wall_thickness: f64,
    /// Piston length, from its rim on the backplate to its bottom, m. Default 0.030.
    pub piston_length: f64,
    /// Thickness of the piston's closed bottom, m. Default 0.008.
    pub piston_bottom_thickness: f64,
    /// Radius of the piston axis from the disc axis, m. Default 0.110.
    pub piston_centre_radius: f64,
    /// Radial clearance between the piston and the bore (the bore's radius is the
    /// piston's plus this), m: the piston is guided by its seal, not by the bore. Default
    /// 5e-5 (0.1 mm on the diameter).
    pub piston_clearance: f64,
    /// Axial width of the band of the piston's wall that the square-section seal grips
    /// (the piston's surface `seal_band`), m. Default 0.004.
    pub seal_width: f64,
    /// Axial distance from the bore's mouth (the housing's front face) to the seal band's
    /// outboard edge, m. Default 0.003.
    pub seal_inset: f64,

    /// Wall of the caliper housing around the bore (half-width of the square housing
    /// block minus the piston radius), m. Default 0.006.
    pub caliper_bore_wall: f64,
    /// Thickness of the caliper's back wall behind the hydraulic cavity, m. Default 0.010.
    pub caliper_back_thickness: f64,
    /// Axial gap between the piston bottom and the cavity face (the fluid), m.
    /// Default 0.002.
    pub cavity_gap: f64,
    /// Axial gap between the housing's front face and the inner backplate, m.
    /// Default 0.0035.
    pub caliper_front_gap: f64,
    /// Radial thickness of the bridge over the disc, m. Default 0.012.
    pub bridge_thickness: f64,
    /// Axial thickness of the fingers behind the outer backplate, m. Default 0.012.
    pub finger_thickness: f64,
    /// Lowest y of the fingers, m. Default 0.086.
    pub finger_bottom_y: f64,
    /// Half-width of the square guide-pin bosses of the caliper, m. Default 0.013.
    pub boss_half_width: f64,
    /// Axial gap between the bosses and the anchor arms, m. Default 0.004.
    pub boss_gap: f64,
    /// |x| of the guide-pin axes, m. Default 0.079.
    pub guide_pin_x: f64,
    /// y of the guide-pin axes, m. Default 0.100.
    pub guide_pin_y: f64,
    /// Guide pin radius, m. Default 0.006.
    pub guide_pin_radius: f64,
    /// Radial thickness of the rubber bushing between pin and boss (the boss hole is
    /// this much larger than the pin), m. Default 0.0025.
    pub bushing_thickness: f64,
    /// Depth the pin is threaded into the anchor arm, m. Default 0.012.
    pub thread_depth: f64,
    /// How far the pin sticks out behind the caliper's back face, m. Default 0.0065.
    pub pin_overhang: f64,

    /// |x| of the anchor arms' inner faces (the abutments), m. Default 0.068.
    pub anchor_arm_inner_x: f64,
    /// |x| of the anchor arms' outer faces, m. Default 0.090.
    pub anchor_arm_outer_x: f64,
    /// Lowest y of the arms and of the inboard beam joining them, m. Default 0.058.
    pub anchor_bottom_y: f64,
    /// Top y of the beam, m. Default 0.072.
    pub anchor_beam_top_y: f64,
    /// Lowest y of the arms' bridge over the disc rim, m. Default 0.125.
    pub anchor_bridge_bottom_y: f64,
    /// Top y of the arms, m. Default 0.138.
    pub anchor_top_y: f64,
    /// How far the arms reach inboard behind the inner backplate, m. Default 0.0135.
    pub anchor_inboard_reach: f64,
    /// Axial thickness of the inboard beam, m. Default 0.010.
    pub anchor_beam_thickness: f64,
    /// How far the arms reach outboard behind the outer backplate, m. Default 0.0035.
    pub anchor_outboard_reach: f64,
    /// Axial clearance of the anchor bridge from the disc faces, m. Default 0.0005.
    pub anchor_disc_clearance: f64,

    /// x of the accelerometer on the caliper's piston-side back face, m. Default 0.0.
    pub accelerometer_x: f64,
    /// y of the accelerometer on the caliper's back face, m. Default 0.110.
    pub accelerometer_y: f64,
}

impl Default for BrakeGeometry {
    fn default() -> Self {
        BrakeGeometry {
            refinement: Refinement::default(),
            element_size: 0.008,
            element: ElementKind::C3D8I,
            disc_outer_radius: 0.138,
            disc_inner_radius: 0.080,
            disc_thickness: 0.022,
            ventilated: true,
            cheek_thickness: 0.0065,
            vane_count: 40,
            hat_height: 0.040,
            hat_wall_thickness: 0.005,
            hat_top_thickness: 0.007,
            centre_bore_radius: 0.0335,
            bolt_circle_radius: 0.056,
            bolt_hole_radius: 0.0075,
            bolt_count: 5,
            pad_inner_radius: 0.086,
            pad_outer_radius: 0.131,
            pad_arc: 1.0,
            lining_thickness: 0.010,
            backplate_thickness: 0.0055,
            backplate_margin: 0.003,
            ear_inner_radius: 0.100,
            ear_outer_radius: 0.122,
            ear_tip_x: 0.0675,
            piston_radius: 0.0285,
            piston_wall_thickness: 0.0045,
            piston_length: 0.030,
            piston_bottom_thickness: 0.008,
            piston_centre_radius: 0.110,
            piston_clearance: 5e-5,
            seal_width: 0.004,
            seal_inset: 0.003,
            caliper_bore_wall: 0.006,
            caliper_back_thickness: 0.010,
            cavity_gap: 0.002,
            caliper_front_gap: 0.0035,
            bridge_thickness: 0.012,
            finger_thickness: 0.012,
            finger_bottom_y: 0.086,
            boss_half_width: 0.013,
            boss_gap: 0.004,
            guide_pin_x: 0.079,
            guide_pin_y: 0.100,
            guide_pin_radius: 0.006,
            bushing_thickness: 0.0025,
            thread_depth: 0.012,
            pin_overhang: 0.0065,
            anchor_arm_inner_x: 0.068,
            anchor_arm_outer_x: 0.090,
            anchor_bottom_y: 0.058,
            anchor_beam_top_y: 0.072,
            anchor_bridge_bottom_y: 0.125,
            anchor_top_y: 0.138,
            anchor_inboard_reach: 0.0135,
            anchor_beam_thickness: 0.010,
            anchor_outboard_reach: 0.0035,
            anchor_disc_clearance: 0.0005,
            accelerometer_x: 0.0,
            accelerometer_y: 0.110,
        }
    }
}

/// The parts the generator builds, in this order.
pub const PART_NAMES: [&str; 10] = [
    "disc",
    "inner_lining",
    "outer_lining",
    "inner_backplate",
    "outer_backplate",
    "piston",
    "caliper",
    "anchor",
    "guide_pin_1",
    "guide_pin_2",
];

/// A dimension that cannot build a valid brake: the geometry key and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("brake_corner.{key}: {message}")]
pub struct GeometryError {
    /// The [`BrakeGeometry`] field at fault.
    pub key: String,
    pub message: String,
}

fn err(key: impl Into<String>, message: impl Into<String>) -> GeometryError {
    GeometryError { key: key.into(), message: message.into() }
}

/// Axial positions of the stack, m (derived from the geometry).
#[derive(Debug, Clone, Copy)]
pub struct Stack {
    /// Inboard friction face of the disc.
    pub disc_in: f64,
    /// Outboard friction face of the disc.
    pub disc_out: f64,
    /// Inner lining's back face (on the inner backplate).
    pub inner_lining_back: f64,
    /// Inner backplate's back face (on the piston rim).
    pub inner_backplate_back: f64,
    /// Piston bottom face (pressure).
    pub piston_bottom: f64,
    /// Caliper cavity face (pressure).
    pub cavity_face: f64,
    /// Caliper back face (accelerometer side).
    pub caliper_back: f64,
    /// Caliper housing front face.
    pub housing_front: f64,
    pub outer_lining_back: f64,
    /// Outer backplate's back face (on the fingers).
    pub outer_backplate_back: f64,
    /// Fingers' back face.
    pub finger_back: f64,
    /// Anchor arms' inboard end (guide-pin threads start here).
    pub anchor_in: f64,
    /// Anchor arms' outboard end.
    pub anchor_out: f64,
    /// Caliper bosses' front face.
    pub boss_front: f64,
    /// Hat mounting face.
    pub hat_top: f64,
}

impl BrakeGeometry {
    /// Axial positions of every face in the stack.
    pub fn stack(&self) -> Stack {
        let disc_in = -0.5 * self.disc_thickness;
        let disc_out = 0.5 * self.disc_thickness;
        let inner_lining_back = disc_in - self.lining_thickness;
        let inner_backplate_back = inner_lining_back - self.backplate_thickness;
        let piston_bottom = inner_backplate_back - self.piston_length;
        let cavity_face = piston_bottom - self.cavity_gap;
        let caliper_back = cavity_face - self.caliper_back_thickness;
        let housing_front = inner_backplate_back - self.caliper_front_gap;
        let outer_lining_back = disc_out + self.lining_thickness;
        let outer_backplate_back = outer_lining_back + self.backplate_thickness;
        let finger_back = outer_backplate_back + self.finger_thickness;
        let anchor_in = inner_backplate_back - self.anchor_inboard_reach;
        let anchor_out = outer_backplate_back + self.anchor_outboard_reach;
        let boss_front = anchor_in - self.boss_gap;
        let hat_top = disc_out + self.hat_height;
        Stack {
            disc_in,
            disc_out,
            inner_lining_back,
            inner_backplate_back,
            piston_bottom,
            cavity_face,
            caliper_back,
            housing_front,
            outer_lining_back,
            outer_backplate_back,
            finger_back,
            anchor_in,
            anchor_out,
            boss_front,
            hat_top,
        }
    }

    /// Effective friction radius of an annular-sector lining under uniform pressure,
    /// (2/3)(ro^3 - ri^3)/(ro^2 - ri^2), m.
    pub fn effective_radius(&self) -> f64 {
        let (ri, ro) = (self.pad_inner_radius, self.pad_outer_radius);
        2.0 / 3.0 * (ro.powi(3) - ri.powi(3)) / (ro * ro - ri * ri)
    }

    /// Piston area, m^2.
    pub fn piston_area(&self) -> f64 {
        PI * self.piston_radius * self.piston_radius
    }

    /// Static brake torque of both pads at `pressure` (Pa) and friction coefficient `mu`:
    /// 2 mu p A_piston r_eff, N m.
    pub fn static_torque(&self, pressure: f64, mu: f64) -> f64 {
        2.0 * mu * pressure * self.piston_area() * self.effective_radius()
    }

    /// y of the piston (and bore) axis.
    pub fn piston_y(&self) -> f64 {
        self.piston_centre_radius
    }

    /// Axial extent (z from, z to) of the seal band on the piston's wall, m.
    pub fn seal_band(&self) -> (f64, f64) {
        let hi = self.stack().housing_front - self.seal_inset;
        (hi - self.seal_width, hi)
    }

    /// The piston wall's z levels from the top of its closed bottom to its rim, with the
    /// seal band's edges among them.
    fn piston_wall_levels(&self, bottom_top: f64) -> Vec<f64> {
        let (lo, hi) = self.seal_band();
        let rim = self.stack().inner_backplate_back;
        join_levels(&[
            levels(bottom_top, lo, self.div(lo - bottom_top, 2)),
            levels(lo, hi, self.div(self.seal_width, 1)),
            levels(hi, rim, self.div(rim - hi, 1)),
        ])
    }

    /// The anchor's axial cuts, sorted: its ends, the threads' and the beam's ends, and
    /// the faces of the stack it spans (the disc's with the anchor's clearance).
    fn anchor_cuts(&self) -> Vec<f64> {
        let st = self.stack();
        let clear = self.anchor_disc_clearance;
        let mut cuts = vec![
            st.anchor_in,
            st.anchor_in + self.thread_depth,
            st.anchor_in + self.anchor_beam_thickness,
            st.inner_backplate_back,
            st.inner_lining_back,
            st.disc_in - clear,
            st.disc_out + clear,
            st.outer_lining_back,
            st.outer_backplate_back,
            st.anchor_out,
        ];
        cuts.sort_by(f64::total_cmp);
        cuts
    }

    /// Half-width of the square caliper block around the bore.
    pub fn bore_block_half(&self) -> f64 {
        self.piston_radius + self.caliper_bore_wall
    }

    /// Checks the dimensions before building; each failure names the key to change.
    pub fn validate(&self) -> Result<(), GeometryError> {
        macro_rules! positive {
            ($($f:ident),*) => {$(
                if !(self.$f > 0.0) || !self.$f.is_finite() {
                    return Err(err(stringify!($f), format!("must be a positive length, got {}", self.$f)));
                }
            )*};
        }
        positive!(
            element_size,
            disc_outer_radius,
            disc_inner_radius,
            disc_thickness,
            cheek_thickness,
            hat_height,
            hat_wall_thickness,
            hat_top_thickness,
            centre_bore_radius,
            bolt_circle_radius,
            bolt_hole_radius,
            pad_inner_radius,
            pad_outer_radius,
            pad_arc,
            lining_thickness,
            backplate_thickness,
            backplate_margin,
            ear_inner_radius,
            ear_outer_radius,
            ear_tip_x,
            piston_radius,
            piston_wall_thickness,
            piston_length,
            piston_bottom_thickness,
            piston_centre_radius,
            seal_width,
            seal_inset,
            caliper_bore_wall,
            caliper_back_thickness,
            cavity_gap,
            caliper_front_gap,
            bridge_thickness,
            finger_thickness,
            finger_bottom_y,
            boss_half_width,
            boss_gap,
            guide_pin_x,
            guide_pin_y,
            guide_pin_radius,
            bushing_thickness,
            thread_depth,
            pin_overhang,
            anchor_arm_inner_x,
            anchor_arm_outer_x,
            anchor_bottom_y,
            anchor_beam_top_y,
            anchor_bridge_bottom_y,
            anchor_top_y,
            anchor_inboard_reach,
            anchor_beam_thickness,
            anchor_outboard_reach,
            anchor_disc_clearance
        );
        for (key, v) in [("accelerometer_x", self.accelerometer_x), ("accelerometer_y", self.accelerometer_y)] {
            if !v.is_finite() {
                return Err(err(key, format!("must be a finite position (m), got {v}")));
            }
        }
        let s = self.refinement.scale();
        if !(s > 0.05 && s <= 4.0) {
            return Err(err("refinement", format!("scale must lie in (0.05, 4], got {s}")));
        }
        if self.element == ElementKind::C3D6 {
            return Err(err("element", "the generator builds hexahedra: use C3D8I or C3D8"));
        }
        let g = self;
        let need = |ok: bool, key: &'static str, msg: String| if ok { Ok(()) } else { Err(err(key, msg)) };
        need(g.bolt_count >= 3 && g.bolt_count <= 10, "bolt_count", format!("{} bolts: use 3 to 10", g.bolt_count))?;
        self.check_size()?;
        need(
            g.disc_inner_radius < g.disc_outer_radius,
            "disc_inner_radius",
            format!("{} must be below disc_outer_radius {}", g.disc_inner_radius, g.disc_outer_radius),
        )?;
        if g.ventilated {
            need(
                2.0 * g.cheek_thickness < g.disc_thickness,
                "cheek_thickness",
                format!(
                    "two cheeks of {} m do not leave a vane gap in a {} m disc",
                    g.cheek_thickness, g.disc_thickness
                ),
            )?;
            need(g.vane_count >= 8, "vane_count", format!("{} vanes: use at least 8", g.vane_count))?;
        } else {
            need(
                g.cheek_thickness < g.disc_thickness,
                "cheek_thickness",
                format!(
                    "the hat joins the ring over {} m, more than the disc thickness {}",
                    g.cheek_thickness, g.disc_thickness
                ),
            )?;
        }
        let wall_in = g.disc_inner_radius - g.hat_wall_thickness;
        need(
            g.centre_bore_radius + 0.002 < g.bolt_circle_radius - g.bolt_hole_radius,
            "bolt_hole_radius",
            "the bolt holes reach the centre bore".into(),
        )?;
        need(
            g.bolt_circle_radius + g.bolt_hole_radius + 0.002 < wall_in,
            "bolt_circle_radius",
            format!("the bolt holes reach the hat wall (its inner radius is {wall_in} m)"),
        )?;
        let half_sector = PI / g.bolt_count as f64;
        need(
            g.bolt_hole_radius < 0.8 * g.bolt_circle_radius * half_sector.sin(),
            "bolt_hole_radius",
            "neighbouring bolt holes overlap".into(),
        )?;
        need(
            g.hat_top_thickness < g.hat_height,
            "hat_top_thickness",
            "the hat top is thicker than the hat is high".into(),
        )?;
        need(g.pad_inner_radius < g.pad_outer_radius, "pad_inner_radius", "must be below pad_outer_radius".into())?;
        need(
            g.pad_inner_radius - g.backplate_margin >= g.disc_inner_radius,
            "pad_inner_radius",
            format!("the backplate reaches inside the friction ring (disc_inner_radius {})", g.disc_inner_radius),
        )?;
        need(
            g.pad_outer_radius <= g.disc_outer_radius,
            "pad_outer_radius",
            format!("the lining overhangs the disc (disc_outer_radius {})", g.disc_outer_radius),
        )?;
        need(g.pad_arc < 0.5 * PI, "pad_arc", format!("{} rad is more than a quarter turn", g.pad_arc))?;
        let bp_in = g.pad_inner_radius - g.backplate_margin;
        let bp_out = g.pad_outer_radius + g.backplate_margin;
        need(
            g.ear_inner_radius > bp_in && g.ear_outer_radius < bp_out && g.ear_inner_radius < g.ear_outer_radius,
            "ear_inner_radius",
            format!(
                "the ear band [{}, {}] must lie inside the backplate's radial span ({bp_in}, {bp_out})",
                g.ear_inner_radius, g.ear_outer_radius
            ),
        )?;
        let beta = self.backplate_half_arc();
        let ear_root_x = g.ear_outer_radius * beta.sin();
        need(
            g.ear_tip_x > ear_root_x + 0.002,
            "ear_tip_x",
            format!("the ear tips must lie beyond the backplate body (|x| > {:.4} m)", ear_root_x + 0.002),
        )?;
        need(
            g.ear_tip_x < g.anchor_arm_inner_x,
            "ear_tip_x",
            format!("the ear tips reach into the anchor arms at |x| = {}", g.anchor_arm_inner_x),
        )?;
        let body_corner_x = bp_out * beta.sin();
        need(
            body_corner_x < g.anchor_arm_inner_x - 0.0005,
            "pad_arc",
            format!(
                "the backplate's outer corners reach |x| = {body_corner_x:.4} m, into the anchor arms at {}",
                g.anchor_arm_inner_x
            ),
        )?;
        let lining_corner_x = g.pad_outer_radius * (0.5 * g.pad_arc).sin();
        need(lining_corner_x < g.anchor_arm_inner_x, "pad_arc", "the linings reach into the anchor arms".into())?;
        need(g.piston_wall_thickness < g.piston_radius, "piston_wall_thickness", "must be below piston_radius".into())?;
        need(
            g.piston_bottom_thickness < g.piston_length,
            "piston_bottom_thickness",
            "must be below piston_length".into(),
        )?;
        let st = self.stack();
        need(
            st.piston_bottom < st.housing_front,
            "caliper_front_gap",
            "the piston does not reach into the bore".into(),
        )?;
        need(
            g.piston_clearance.is_finite()
                && g.piston_clearance >= 0.0
                && g.piston_clearance < 0.5 * g.caliper_bore_wall,
            "piston_clearance",
            format!(
                "{} m: give a radial clearance from 0 to half the caliper_bore_wall ({} m)",
                g.piston_clearance,
                0.5 * g.caliper_bore_wall
            ),
        )?;
        let (seal_lo, seal_hi) = self.seal_band();
        need(
            seal_lo > st.piston_bottom + g.piston_bottom_thickness,
            "seal_inset",
            format!("the seal band (z from {seal_lo:.4} to {seal_hi:.4} m) must lie on the piston's wall, above its closed bottom (z = {:.4} m): lower seal_inset or seal_width", st.piston_bottom + g.piston_bottom_thickness),
        )?;
        let bridge_low = g.piston_y() + g.bore_block_half();
        need(bridge_low > g.disc_outer_radius + 0.002, "caliper_bore_wall", format!("the caliper bridge (from y = {bridge_low:.4} m) must clear the disc rim ({} m) by 2 mm: raise piston_centre_radius or caliper_bore_wall", g.disc_outer_radius))?;
        need(bridge_low > bp_out, "piston_centre_radius", "the caliper bridge cuts into the backplates".into())?;
        let bore_low = g.piston_y() - g.bore_block_half();
        need(
            bore_low > g.anchor_beam_top_y,
            "anchor_beam_top_y",
            format!("the anchor beam reaches the caliper housing (from y = {bore_low:.4} m)"),
        )?;
        need(
            g.finger_bottom_y < bridge_low && g.finger_bottom_y > g.disc_inner_radius,
            "finger_bottom_y",
            format!("must lie between the hat (r {}) and the bridge (y {bridge_low:.4})", g.disc_inner_radius),
        )?;
        need(
            g.bore_block_half() < g.anchor_arm_inner_x - 0.004,
            "caliper_bore_wall",
            "the caliper housing reaches into the anchor arms".into(),
        )?;
        need(
            g.guide_pin_x - g.boss_half_width > g.bore_block_half(),
            "guide_pin_x",
            "the bosses overlap the bore housing".into(),
        )?;
        need(
            g.anchor_arm_inner_x < g.guide_pin_x - g.guide_pin_radius - 0.002
                && g.guide_pin_x + g.guide_pin_radius + 0.002 < g.anchor_arm_outer_x,
            "guide_pin_x",
            format!(
                "the pin hole must lie inside the anchor arm x range [{}, {}]",
                g.anchor_arm_inner_x, g.anchor_arm_outer_x
            ),
        )?;
        need(g.anchor_bottom_y < g.anchor_beam_top_y && g.anchor_beam_top_y < g.guide_pin_y - g.guide_pin_radius - 0.002 && g.guide_pin_y + g.guide_pin_radius + 0.002 < g.anchor_bridge_bottom_y && g.anchor_bridge_bottom_y < g.anchor_top_y, "guide_pin_y", "the arm's y levels must run anchor_bottom_y < anchor_beam_top_y < pin hole < anchor_bridge_bottom_y < anchor_top_y".into())?;
        let hole_half = self.pin_hole_half();
        need(
            hole_half <= (g.anchor_arm_outer_x - g.anchor_arm_inner_x) * 0.5 + 1e-12,
            "anchor_arm_outer_x",
            "the arm is too narrow for the pin hole block".into(),
        )?;
        let rim_y = (g.disc_outer_radius.powi(2) - g.anchor_arm_inner_x.powi(2)).max(0.0).sqrt();
        need(
            g.anchor_bridge_bottom_y > rim_y + 0.002,
            "anchor_bridge_bottom_y",
            format!("the anchor bridge must clear the disc rim, which reaches y = {rim_y:.4} m at the arms"),
        )?;
        let ear_y_hi = g.ear_outer_radius * beta.cos();
        let ear_y_lo = g.ear_inner_radius * beta.cos();
        need(
            ear_y_lo > g.anchor_bottom_y && ear_y_hi < g.anchor_bridge_bottom_y,
            "ear_inner_radius",
            "the ears must face the anchor arms' abutment faces".into(),
        )?;
        need(
            g.boss_half_width > g.guide_pin_radius + g.bushing_thickness + 0.002,
            "boss_half_width",
            "the boss wall around the bushing is thinner than 2 mm".into(),
        )?;
        need(st.boss_front > st.caliper_back + 0.004, "boss_gap", "the bosses have no length left".into())?;
        need(
            st.anchor_in + g.anchor_beam_thickness < st.housing_front + 1e-12 || g.anchor_beam_top_y < bore_low,
            "anchor_beam_thickness",
            "the beam reaches the housing".into(),
        )?;
        need(
            g.thread_depth < g.anchor_inboard_reach + g.backplate_thickness + g.lining_thickness,
            "thread_depth",
            "the thread is deeper than the arm".into(),
        )?;
        need(
            st.anchor_in > st.housing_front - 0.02 && st.anchor_in < st.housing_front,
            "anchor_inboard_reach",
            "the arms must end inboard of the caliper's front face, within 20 mm".into(),
        )?;
        need(
            g.guide_pin_radius + g.bushing_thickness < g.boss_half_width,
            "bushing_thickness",
            "the bushing hole is wider than the boss".into(),
        )?;
        let ax = g.accelerometer_x.abs();
        need(
            ax <= g.bore_block_half() && (g.accelerometer_y - g.piston_y()).abs() <= g.bore_block_half(),
            "accelerometer_x",
            "the accelerometer must sit on the housing's back face behind the bore".into(),
        )?;
        Ok(())
    }

    /// Refuses dimensions whose mesh would have more than [`NODE_LIMIT`] nodes, before
    /// anything is allocated, naming the key that makes it so.
    fn check_size(&self) -> Result<(), GeometryError> {
        let nodes = self.node_estimate();
        if nodes <= NODE_LIMIT as f64 {
            return Ok(());
        }
        let (key, why) = self.largest_contributor();
        let hint = match key.as_str() {
            "element_size" | "refinement" => format!("{why}: raise element_size or lower refinement"),
            "vane_count" => format!("{why}: check the value"),
            _ => format!("{why}: check the value and its unit (m, rad)"),
        };
        Err(err(key, format!("{}; {hint}", too_many_nodes("the brake corner", nodes))))
    }

    /// The key whose default value shrinks the node estimate most (the one most
    /// responsible for an absurd mesh), and a note of its value against the default.
    fn largest_contributor(&self) -> (String, String) {
        use serde_json::Value;
        let fallback = || ("element_size".to_string(), format!("element_size = {} m", self.element_size));
        let (Ok(Value::Object(here)), Ok(Value::Object(default))) =
            (serde_json::to_value(self), serde_json::to_value(BrakeGeometry::default()))
        else {
            return fallback();
        };
        // the smallest estimate with one key reset; among keys that leave it infinite (two
        // absurd values), the one furthest from its default
        let mut best: Option<(f64, f64, &String)> = None;
        for (k, v) in &here {
            let Some(dv) = default.get(k).filter(|dv| *dv != v) else { continue };
            let mut reset = here.clone();
            reset.insert(k.clone(), dv.clone());
            let Ok(g) = serde_json::from_value::<BrakeGeometry>(Value::Object(reset)) else { continue };
            let n = g.node_estimate();
            let far = match (v.as_f64(), dv.as_f64()) {
                (Some(a), Some(b)) if a > 0.0 && b > 0.0 => (a / b).ln().abs(),
                _ => 0.0,
            };
            if best.is_none_or(|(bn, bf, _)| n < bn || (n == bn && far > bf)) {
                best = Some((n, far, k));
            }
        }
        match best {
            Some((_, _, k)) => (k.clone(), format!("{k} = {} (default {})", here[k], default[k])),
            None => fallback(),
        }
    }

    /// Half angle of the backplate body, rad.
    fn backplate_half_arc(&self) -> f64 {
        0.5 * self.pad_arc + self.backplate_margin / self.pad_outer_radius
    }

    fn pin_hole_half(&self) -> f64 {
        0.5 * (self.anchor_arm_outer_x - self.anchor_arm_inner_x).min(2.0 * (self.guide_pin_radius + 0.005))
    }

    /// Number of divisions for a length `len` (at least `min`).
    fn div(&self, len: f64, min: usize) -> usize {
        self.div_f64(len, min) as usize
    }

    /// [`Self::div`] before the cast: any length gives a count, however large, that can be
    /// added and multiplied without overflow (an infinite one stays infinite).
    fn div_f64(&self, len: f64, min: usize) -> f64 {
        let h = self.element_size / self.refinement.scale();
        (len / h).round().max(min as f64)
    }

    /// The number of nodes the generator lays out for these dimensions, found from the
    /// division counts alone, before anything is built: for each extruded region, the
    /// points of its cross-section times the z levels it spans. An upper bound, 1.3-1.5
    /// times the built count for the shipped dimensions (20,272 against 14,412 nodes at
    /// the default refinement, 128,361 against 89,144 at the fine one); a float, so that a
    /// dimension of 1e308 gives infinity rather than an overflow.
    pub fn node_estimate(&self) -> f64 {
        let d = |len: f64, min: usize| self.div_f64(len, min);
        let st = self.stack();
        // a filled disk of an n-side square core and `layers` rings; an O-grid ring
        let disk = |n: f64, layers: f64| (n + 1.0) * (n + 1.0) + 4.0 * n * layers;
        let ring = |around: f64, layers: f64| around * (layers + 1.0);
        let mut total = 0.0;

        // disc: friction ring and hat wall (polar), hat top (an O-grid about each bolt hole)
        let n = self.angular_divisions_f64();
        let (r_ri, r_wi) = (self.disc_inner_radius, self.disc_inner_radius - self.hat_wall_thickness);
        let nb = self.bolt_count as f64;
        let per = (n / nb).floor();
        let nr = d(r_wi - self.centre_bore_radius, 4);
        let top_layers = d(0.5 * (r_wi - self.centre_bore_radius) - self.bolt_hole_radius, 2);
        let zc = self.cheek_thickness;
        let ring_z = if self.ventilated {
            2.0 * d(zc, 2) + d(self.disc_thickness - 2.0 * zc, 1)
        } else {
            d(self.disc_thickness - zc, 2) + d(zc, 1)
        };
        let top0 = st.hat_top - self.hat_top_thickness;
        let (hat_z, top_z) = (d(top0 - st.disc_out, 2), d(self.hat_top_thickness, 2));
        // each region over the levels it keeps: the ring through the disc, the wall from the
        // outboard cheek to the hat top, the top through its thickness
        total += (d(self.disc_outer_radius - r_ri, 3) + 1.0) * (n + 1.0) * (ring_z + 1.0)
            + (d(self.hat_wall_thickness, 1) + 1.0) * (n + 1.0) * (d(zc, 1) + hat_z + top_z + 1.0)
            + nb * ring(2.0 * nr + 2.0 * per, top_layers) * (top_z + 1.0);

        // linings: annular sectors
        let rm = 0.5 * (self.pad_inner_radius + self.pad_outer_radius);
        let lining = (d(self.pad_outer_radius - self.pad_inner_radius, 4) + 1.0)
            * (d(self.pad_arc * rm, 4) + 1.0)
            * (d(self.lining_thickness, 3) + 1.0);
        total += 2.0 * lining;

        // backplates: an annular sector with an ear at each end
        let (bp_in, bp_out) =
            (self.pad_inner_radius - self.backplate_margin, self.pad_outer_radius + self.backplate_margin);
        let band = d(self.ear_outer_radius - self.ear_inner_radius, 2);
        let radial = d(self.ear_inner_radius - bp_in, 1) + band + d(bp_out - self.ear_outer_radius, 1) + 1.0;
        let beta = self.backplate_half_arc();
        let ear_len = (self.ear_tip_x - 0.5 * (self.ear_inner_radius + self.ear_outer_radius) * beta.sin()).abs();
        let section =
            radial * (d(2.0 * beta * 0.5 * (bp_in + bp_out), 4) + 1.0) + 2.0 * (band + 1.0) * (d(ear_len, 1) + 1.0);
        total += 2.0 * section * (d(self.backplate_thickness, 2) + 1.0);

        // piston: a cup, a filled disk inside a ring
        let a = self.bore_block_half();
        let n_bore = {
            let n = d(2.0 * a, 4);
            n + n % 2.0
        };
        let r_in = self.piston_radius - self.piston_wall_thickness;
        let section = disk(n_bore, d(0.55 * r_in, 2)) + ring(4.0 * n_bore, d(self.piston_wall_thickness, 2));
        let bottom_top = st.piston_bottom + self.piston_bottom_thickness;
        let (seal_lo, seal_hi) = self.seal_band();
        let wall = d(seal_lo - bottom_top, 2) + d(self.seal_width, 1) + d(st.inner_backplate_back - seal_hi, 1);
        total += section * (d(self.piston_bottom_thickness, 2) + wall + 1.0);

        // caliper: housing (a grid with the bore and the bosses' O-grids), bridge, fingers
        let (yp, b) = (self.piston_y(), self.boss_half_width);
        let (xp, ypn) = (self.guide_pin_x, self.guide_pin_y);
        let x_clear = (self.anchor_arm_inner_x - 0.002).min(xp - b);
        let n_boss = 2.0 * d(b, 1);
        let n_bridge = d(self.bridge_thickness, 2);
        let xs = 2.0 * (d(x_clear - a, 1) + d(xp - b - x_clear, 1) + n_boss) + n_bore + 1.0;
        let y_lo = (yp - a).min(ypn - b);
        let below = if y_lo < yp - a - 1e-9 { d(yp - a - y_lo, 1) } else { 0.0 };
        let ys = below + n_bore + n_bridge + 1.0;
        let hole_r = self.guide_pin_radius + self.bushing_thickness;
        let section = xs * ys
            + ring(4.0 * n_bore, d(self.caliper_bore_wall, 2))
            + disk(n_bore, d(0.55 * self.piston_radius, 2))
            + 2.0 * ring(2.0 * n_boss + 2.0 * ys, d(b - hole_r, 2));
        let house_z = d(self.caliper_back_thickness, 2)
            + d(st.boss_front - st.cavity_face, 2)
            + d(st.housing_front - st.boss_front, 1)
            + 1.0;
        let bridge_z = d(st.outer_backplate_back - st.housing_front, 4) + d(self.finger_thickness, 2) + 1.0;
        let fingers = (d(yp + a - self.finger_bottom_y, 3) + 1.0) * (d(self.finger_thickness, 2) + 1.0);
        total += section * house_z + (n_bore + 1.0) * ((n_bridge + 1.0) * bridge_z + fingers);

        // anchor: a grid over both arms and the beam, the pin holes' O-grids and fills
        let (xi, xo) = (self.anchor_arm_inner_x, self.anchor_arm_outer_x);
        let h = self.pin_hole_half();
        let n_hole = 2.0 * d(h, 1);
        let side = |lo: f64, hi: f64| if hi - lo > 1e-9 { d(hi - lo, 1) } else { 0.0 };
        let arm_xs = side(xi, xp - h) + n_hole + side(xp + h, xo) + 1.0;
        let beam_ys = d(self.anchor_beam_top_y - self.anchor_bottom_y, 2) + 1.0;
        let ys = beam_ys
            + side(self.anchor_beam_top_y, ypn - h)
            + n_hole
            + side(ypn + h, self.anchor_bridge_bottom_y)
            + d(self.anchor_top_y - self.anchor_bridge_bottom_y, 2);
        let rp = self.guide_pin_radius;
        let pin_disk = disk(n_hole, d(0.55 * rp, 1));
        // the arms over their height, the beam between them, the pin holes
        let section =
            2.0 * arm_xs * ys + d(2.0 * xi, 4) * beam_ys + 2.0 * (ring(4.0 * n_hole, d(h - rp, 2)) + pin_disk);
        let cuts = self.anchor_cuts();
        total += section * (cuts.windows(2).map(|w| d(w[1] - w[0], 1)).sum::<f64>() + 1.0);

        // guide pins: a filled disk along the pin
        let pin_z = d(self.pin_overhang, 1)
            + d(st.boss_front - st.caliper_back, 3)
            + d(self.boss_gap, 1)
            + d(self.thread_depth, 2)
            + 1.0;
        total + 2.0 * pin_disk * pin_z
    }

    /// Builds all ten parts, checks every element's Jacobian and that the parts do not
    /// overlap.
    pub fn build(&self) -> Result<Vec<(String, PartMesh)>, GeometryError> {
        self.validate()?;
        let mut parts = vec![
            ("disc".to_string(), self.disc()),
            ("inner_lining".to_string(), self.lining(true)),
            ("outer_lining".to_string(), self.lining(false)),
            ("inner_backplate".to_string(), self.backplate(true)),
            ("outer_backplate".to_string(), self.backplate(false)),
            ("piston".to_string(), self.piston()),
            ("caliper".to_string(), self.caliper()),
            ("anchor".to_string(), self.anchor()),
            ("guide_pin_1".to_string(), self.guide_pin(1)),
            ("guide_pin_2".to_string(), self.guide_pin(2)),
        ];
        for (name, p) in &mut parts {
            p.set_hex_kind(self.element);
            if let Some(e) = quality::first_inverted_element(p) {
                return Err(err(
                    "refinement",
                    format!("part {name}: element {} has a non-positive Jacobian; the dimensions distort it", e + 1),
                ));
            }
        }
        if let Some((a, b, p)) = super::overlap::first_overlap(&parts, 1e-6) {
            return Err(err(
                "refinement",
                format!(
                    "parts {a} and {b} overlap at ({:.4}, {:.4}, {:.4}) m: check the dimensions that place them",
                    p.x, p.y, p.z
                ),
            ));
        }
        Ok(parts)
    }

    // ----- disc ---------------------------------------------------------------------------

    fn angular_divisions(&self) -> usize {
        self.angular_divisions_f64() as usize
    }

    /// The disc's cells around: a multiple of the bolt count (hat sectors) and, if
    /// ventilated, of twice the vane count (a vane and a gap per period). As a float, so
    /// that any vane count gives a count without overflow.
    fn angular_divisions_f64(&self) -> f64 {
        let base = self.div_f64(2.0 * PI * 0.5 * (self.disc_inner_radius + self.disc_outer_radius), 8);
        let bolts = self.bolt_count as u128;
        let unit = if self.ventilated { lcm(bolts, 2 * self.vane_count as u128) } else { 2 * bolts }.max(1) as f64;
        (base / unit).round().max(1.0) * unit
    }

    /// The disc: friction ring (cheeks and vanes if ventilated), hat wall and hat top with
    /// the bolt holes.
    pub fn disc(&self) -> PartMesh {
        const RING: u32 = 0;
        const WALL: u32 = 1;
        const TOP: u32 = 2;
        let n = self.angular_divisions();
        let st = self.stack();
        let r_ri = self.disc_inner_radius;
        let r_wi = r_ri - self.hat_wall_thickness;
        let theta0 = FRAC_PI_2; // a bolt sector boundary at the top
        let thetas: Vec<f64> = (0..=n).map(|j| theta0 + 2.0 * PI * j as f64 / n as f64).collect();
        let rs_ring = levels(r_ri, self.disc_outer_radius, self.div(self.disc_outer_radius - r_ri, 3));
        let rs_wall = levels(r_wi, r_ri, self.div(self.hat_wall_thickness, 1));
        let mut q = Quad2::default();
        q.merge(&Quad2::polar([0.0, 0.0], &rs_ring, &thetas, RING), 1e-9);
        q.merge(&Quad2::polar([0.0, 0.0], &rs_wall, &thetas, WALL), 1e-9);
        // hat top: one O-grid sector about each bolt hole
        let nb = self.bolt_count;
        let per = n / nb;
        let nr = self.div(r_wi - self.centre_bore_radius, 4);
        let ring_layers = self.div(0.5 * (r_wi - self.centre_bore_radius) - self.bolt_hole_radius, 2);
        for s in 0..nb {
            let a0 = theta0 + 2.0 * PI * s as f64 / nb as f64;
            let a1 = a0 + 2.0 * PI / nb as f64;
            let mut loop_pts: Vec<P2> = Vec::new();
            for k in 0..nr {
                let r = self.centre_bore_radius + (r_wi - self.centre_bore_radius) * k as f64 / nr as f64;
                loop_pts.push([r * a0.cos(), r * a0.sin()]);
            }
            for k in 0..per {
                let a = a0 + (a1 - a0) * k as f64 / per as f64;
                loop_pts.push([r_wi * a.cos(), r_wi * a.sin()]);
            }
            for k in 0..nr {
                let r = r_wi - (r_wi - self.centre_bore_radius) * k as f64 / nr as f64;
                loop_pts.push([r * a1.cos(), r * a1.sin()]);
            }
            for k in 0..per {
                let a = a1 - (a1 - a0) * k as f64 / per as f64;
                let r = self.centre_bore_radius;
                loop_pts.push([r * a.cos(), r * a.sin()]);
            }
            let am = 0.5 * (a0 + a1);
            let c = [self.bolt_circle_radius * am.cos(), self.bolt_circle_radius * am.sin()];
            q.merge(&Quad2::ogrid_around_hole(&loop_pts, c, self.bolt_hole_radius, ring_layers, TOP), 1e-9);
        }
        let zc = self.cheek_thickness;
        let z_ring: Vec<f64> = if self.ventilated {
            join_levels(&[
                levels(st.disc_in, st.disc_in + zc, self.div(zc, 2)),
                levels(st.disc_in + zc, st.disc_out - zc, self.div(self.disc_thickness - 2.0 * zc, 1)),
                levels(st.disc_out - zc, st.disc_out, self.div(zc, 2)),
            ])
        } else {
            join_levels(&[
                levels(st.disc_in, st.disc_out - zc, self.div(self.disc_thickness - zc, 2)),
                levels(st.disc_out - zc, st.disc_out, self.div(zc, 1)),
            ])
        };
        let top0 = st.hat_top - self.hat_top_thickness;
        let zs = join_levels(&[
            z_ring,
            levels(st.disc_out, top0, self.div(top0 - st.disc_out, 2)),
            levels(top0, st.hat_top, self.div(self.hat_top_thickness, 2)),
        ]);
        let ventilated = self.ventilated;
        let period = n / self.vane_count.max(1);
        let (gap_lo, gap_hi) = (st.disc_in + zc, st.disc_out - zc);
        let zs2 = zs.clone();
        let mut mesh = extrude(&q, &zs, |tag: Tag, _c, k| {
            let zm = 0.5 * (zs2[k] + zs2[k + 1]);
            match tag.region {
                RING => {
                    if zm > st.disc_out {
                        return false;
                    }
                    if ventilated && zm > gap_lo && zm < gap_hi {
                        return (tag.j as usize) % period < period.div_ceil(2);
                    }
                    true
                }
                WALL => zm > st.disc_out - zc,
                _ => zm > top0,
            }
        });
        merge_coincident_nodes(&mut mesh, 1e-9);
        let tol = 1e-7;
        let (r_in, r_out) = (r_ri, self.disc_outer_radius);
        let on_ring = move |c: Point| {
            let r = c.x.hypot(c.y);
            r > r_in - tol && r < r_out + tol
        };
        let inner = mesh.boundary_faces_where(|c, n| (c.z - st.disc_in).abs() < tol && n.z < -0.99 && on_ring(c));
        let outer = mesh.boundary_faces_where(|c, n| (c.z - st.disc_out).abs() < tol && n.z > 0.99 && on_ring(c));
        let mount = mesh.boundary_faces_where(|c, n| (c.z - st.hat_top).abs() < tol && n.z > 0.99);
        add_surface(&mut mesh, "friction_inner", inner);
        add_surface(&mut mesh, "friction_outer", outer);
        add_surface(&mut mesh, "hat_mount", mount);
        let mut all = Vec::new();
        for s in 0..nb {
            let am = theta0 + 2.0 * PI * (s as f64 + 0.5) / nb as f64;
            let c = Point::new(self.bolt_circle_radius * am.cos(), self.bolt_circle_radius * am.sin(), 0.0);
            let rh = self.bolt_hole_radius;
            let hole = mesh.nodes_where(|p| ((p.x - c.x).hypot(p.y - c.y) - rh).abs() < 1e-7 && p.z > top0 - tol);
            all.extend(hole.iter().copied());
            mesh.node_sets.insert(format!("bolt_hole_{}", s + 1), hole);
        }
        all.sort_unstable();
        mesh.node_sets.insert("bolt_holes".into(), all);
        mesh
    }

    // ----- pads ---------------------------------------------------------------------------

    fn pad_angles(&self, half: f64, h_at: f64) -> Vec<f64> {
        let n = self.div(2.0 * half * h_at, 4);
        levels(FRAC_PI_2 - half, FRAC_PI_2 + half, n)
    }

    /// A lining: an annular sector of friction material.
    pub fn lining(&self, inner: bool) -> PartMesh {
        let st = self.stack();
        let rs = levels(
            self.pad_inner_radius,
            self.pad_outer_radius,
            self.div(self.pad_outer_radius - self.pad_inner_radius, 4),
        );
        let rm = 0.5 * (self.pad_inner_radius + self.pad_outer_radius);
        let thetas = self.pad_angles(0.5 * self.pad_arc, rm);
        let q = Quad2::polar([0.0, 0.0], &rs, &thetas, 0);
        let (z0, z1) = if inner { (st.inner_lining_back, st.disc_in) } else { (st.disc_out, st.outer_lining_back) };
        let zs = levels(z0, z1, self.div(self.lining_thickness, 3));
        let mut mesh = extrude(&q, &zs, |_, _, _| true);
        let tol = 1e-7;
        let (fz, bz, fdir) = if inner { (z1, z0, 1.0) } else { (z0, z1, -1.0) };
        let friction = mesh.boundary_faces_where(|c, n| (c.z - fz).abs() < tol && n.z * fdir > 0.99);
        let back = mesh.boundary_faces_where(|c, n| (c.z - bz).abs() < tol && n.z * fdir < -0.99);
        let face_nodes = mesh.nodes_of_faces(&friction);
        add_surface(&mut mesh, "friction_face", friction);
        add_surface(&mut mesh, "backplate_face", back);
        // the five nodes of the paper's Figure 18: 1 and 5 leading (+X), 2 and 4 trailing,
        // 3 at the centre; 1 and 2 towards the outer radius, 4 and 5 towards the inner
        let (ri, ro) = (self.pad_inner_radius, self.pad_outer_radius);
        let lead = FRAC_PI_2 - 0.35 * self.pad_arc;
        let trail = FRAC_PI_2 + 0.35 * self.pad_arc;
        let spots = [
            (ri + 0.8 * (ro - ri), lead),
            (ri + 0.8 * (ro - ri), trail),
            (rm, FRAC_PI_2),
            (ri + 0.2 * (ro - ri), trail),
            (ri + 0.2 * (ro - ri), lead),
        ];
        for (k, (r, a)) in spots.iter().enumerate() {
            let target = Point::new(r * a.cos(), r * a.sin(), fz);
            let best = face_nodes
                .iter()
                .copied()
                .min_by(|&a, &b| (mesh.nodes[a] - target).norm().total_cmp(&(mesh.nodes[b] - target).norm()));
            if let Some(b) = best {
                mesh.node_sets.insert(format!("fig18_node_{}", k + 1), vec![b]);
            }
        }
        mesh
    }

    /// A backplate: an annular sector a margin larger than the lining, with an abutment ear
    /// at each end whose tip faces an anchor arm.
    pub fn backplate(&self, inner: bool) -> PartMesh {
        const BODY: u32 = 0;
        const EAR: u32 = 1;
        let st = self.stack();
        let bp_in = self.pad_inner_radius - self.backplate_margin;
        let bp_out = self.pad_outer_radius + self.backplate_margin;
        let rs = join_levels(&[
            levels(bp_in, self.ear_inner_radius, self.div(self.ear_inner_radius - bp_in, 1)),
            levels(
                self.ear_inner_radius,
                self.ear_outer_radius,
                self.div(self.ear_outer_radius - self.ear_inner_radius, 2),
            ),
            levels(self.ear_outer_radius, bp_out, self.div(bp_out - self.ear_outer_radius, 1)),
        ]);
        let beta = self.backplate_half_arc();
        let rm = 0.5 * (bp_in + bp_out);
        let thetas = self.pad_angles(beta, rm);
        let mut q = Quad2::polar([0.0, 0.0], &rs, &thetas, BODY);
        let band: Vec<f64> = rs
            .iter()
            .copied()
            .filter(|&r| r >= self.ear_inner_radius - 1e-12 && r <= self.ear_outer_radius + 1e-12)
            .collect();
        for side in [-1.0f64, 1.0] {
            // side +1: leading ear at +X (angle pi/2 - beta)
            let a = FRAC_PI_2 - side * beta;
            let root: Vec<P2> = band.iter().map(|&r| [r * a.cos(), r * a.sin()]).collect();
            let tip: Vec<P2> = root.iter().map(|p| [side * self.ear_tip_x, p[1]]).collect();
            let len = (self.ear_tip_x - root[band.len() / 2][0].abs()).abs();
            let nj = self.div(len, 1);
            let ear = Quad2::structured(band.len() - 1, nj, EAR, |i, j| {
                let t = j as f64 / nj as f64;
                [root[i][0] + (tip[i][0] - root[i][0]) * t, root[i][1] + (tip[i][1] - root[i][1]) * t]
            });
            q.merge(&ear, 1e-9);
        }
        let (z0, z1) = if inner {
            (st.inner_backplate_back, st.inner_lining_back)
        } else {
            (st.outer_lining_back, st.outer_backplate_back)
        };
        let zs = levels(z0, z1, self.div(self.backplate_thickness, 2));
        let mut mesh = extrude(&q, &zs, |_, _, _| true);
        let tol = 1e-7;
        let (lz, bz, ldir) = if inner { (z1, z0, 1.0) } else { (z0, z1, -1.0) };
        let lining_face = mesh.boundary_faces_where(|c, n| (c.z - lz).abs() < tol && n.z * ldir > 0.99);
        let back = mesh.boundary_faces_where(|c, n| (c.z - bz).abs() < tol && n.z * ldir < -0.99);
        add_surface(&mut mesh, "lining_face", lining_face);
        add_surface(&mut mesh, if inner { "piston_face" } else { "finger_face" }, back);
        let beta_c = beta.cos();
        let ym = 0.5 * (self.ear_inner_radius + self.ear_outer_radius) * beta_c;
        let zm = 0.5 * (z0 + z1);
        for (name, side) in [("spring_leading", 1.0), ("spring_trailing", -1.0)] {
            let target = Point::new(side * self.ear_tip_x, ym, zm);
            if let Some(n) = mesh.nearest_node(target) {
                mesh.node_sets.insert(name.into(), vec![n]);
            }
        }
        mesh
    }

    // ----- piston and caliper -------------------------------------------------------------

    fn bore_sides(&self) -> usize {
        let a = self.bore_block_half();
        let n = self.div(2.0 * a, 4);
        n + n % 2
    }

    /// The piston: a cup whose closed bottom takes the pressure and whose rim pushes the
    /// inner backplate.
    pub fn piston(&self) -> PartMesh {
        const CORE: u32 = 0;
        const INNER: u32 = 1;
        const WALL: u32 = 2;
        let st = self.stack();
        let c = [0.0, self.piston_y()];
        let n_side = self.bore_sides();
        let r_in = self.piston_radius - self.piston_wall_thickness;
        let layers = self.div(0.55 * r_in, 2);
        let mut q = Quad2::disk(c, r_in, n_side, layers, CORE, INNER);
        let sq = square_loop(c, 1.0, 1.0, n_side, n_side);
        let circ = |r: f64| -> Vec<P2> { hole_points(&sq, c, r) };
        q.merge(
            &Quad2::blend_ring(&circ(r_in), &circ(self.piston_radius), self.div(self.piston_wall_thickness, 2), WALL),
            1e-9,
        );
        let bottom_top = st.piston_bottom + self.piston_bottom_thickness;
        let zs = join_levels(&[
            levels(st.piston_bottom, bottom_top, self.div(self.piston_bottom_thickness, 2)),
            self.piston_wall_levels(bottom_top),
        ]);
        let zs2 = zs.clone();
        let mut mesh = extrude(&q, &zs, |tag, _, k| tag.region == WALL || 0.5 * (zs2[k] + zs2[k + 1]) < bottom_top);
        let tol = 1e-7;
        let bottom = mesh.boundary_faces_where(|p, n| (p.z - st.piston_bottom).abs() < tol && n.z < -0.99);
        let rim = mesh.boundary_faces_where(|p, n| (p.z - st.inner_backplate_back).abs() < tol && n.z > 0.99);
        let (cx, cy, rp) = (c[0], c[1], self.piston_radius);
        let outer = mesh.boundary_faces_where(|p, n| {
            let (dx, dy) = (p.x - cx, p.y - cy);
            let d = dx.hypot(dy);
            n.z.abs() < 0.01 && (n.x * dx + n.y * dy) / d > 0.9 && d > rp - self.piston_wall_thickness * 0.5
        });
        add_surface(&mut mesh, "bottom", bottom);
        add_surface(&mut mesh, "backplate_face", rim);
        let (seal_lo, seal_hi) = self.seal_band();
        let part = &mesh;
        let seal: Vec<super::Face> = outer
            .iter()
            .copied()
            .filter(|&f| {
                let z = part.face_centre_normal(f).0.z;
                z > seal_lo && z < seal_hi
            })
            .collect();
        add_surface(&mut mesh, "outer_wall", outer);
        add_surface(&mut mesh, "seal_band", seal);
        mesh
    }

    /// The caliper: housing with the bore and the hydraulic cavity, two guide-pin bosses,
    /// the bridge over the disc rim and the fingers behind the outer backplate.
    pub fn caliper(&self) -> PartMesh {
        const CART: u32 = 0;
        const BORE: u32 = 1;
        const BORE_FILL: u32 = 2;
        const BOSS: u32 = 3;
        let st = self.stack();
        let a = self.bore_block_half();
        let yp = self.piston_y();
        let b = self.boss_half_width;
        let (xp, ypn) = (self.guide_pin_x, self.guide_pin_y);
        // housing cells beyond this |x| stop short of the anchor arms (2 mm clear); it
        // coincides with the bosses' edge where it can, so no sliver column appears
        let x_clear = (self.anchor_arm_inner_x - 0.002).min(xp - b);
        let y_top = yp + a + self.bridge_thickness;
        let y_lo = (yp - a).min(ypn - b);
        let n_bore = self.bore_sides();
        let n_boss = 2 * self.div(b, 1);
        // x levels: the bore block and boss blocks are single intervals
        let xs = {
            let mut v = vec![
                levels(a, x_clear, self.div(x_clear - a, 1)),
                levels(x_clear, xp - b, self.div(xp - b - x_clear, 1)),
                levels(xp - b, xp + b, n_boss),
            ];
            let pos = join_levels(&v);
            let neg: Vec<f64> = pos.iter().rev().map(|x| -x).collect();
            v.clear();
            join_levels(&[neg, levels(-a, a, n_bore), pos])
        };
        let n_bridge = self.div(self.bridge_thickness, 2);
        let ys = join_levels(&[
            if y_lo < yp - a - 1e-9 { levels(y_lo, yp - a, self.div(yp - a - y_lo, 1)) } else { vec![yp - a] },
            levels(yp - a, yp + a, n_bore),
            levels(yp + a, y_top, n_bridge),
        ]);
        // the boss blocks take the grid rows that enclose the boss's nominal extent, so
        // that they share the housing's y levels and keep at least the nominal wall
        // around the hole (which stays where it is)
        let k0 = (0..ys.len()).rev().find(|&k| ys[k] <= ypn - b + 1e-9).unwrap_or(0);
        let k1 = (0..ys.len()).find(|&k| ys[k] >= ypn + b - 1e-9).unwrap_or(ys.len() - 1);
        let boss_y = (ys[k0], ys[k1]);
        let in_block = |c: P2, cx: f64, cy: f64, h: f64| (c[0] - cx).abs() < h && (c[1] - cy).abs() < h;
        let in_boss = |c: P2, sx: f64| (c[0] - sx * xp).abs() < b && c[1] > boss_y.0 && c[1] < boss_y.1;
        let mut q = Quad2::default();
        let cart = Quad2::grid(&xs, &ys, CART);
        let mut keep_cart = Quad2::default();
        for (k, quad) in cart.quads.iter().enumerate() {
            let cc = cart.centroid(k);
            if in_block(cc, 0.0, yp, a) || in_boss(cc, 1.0) || in_boss(cc, -1.0) {
                continue;
            }
            keep_cart.quads.push(*quad);
            keep_cart.tags.push(cart.tags[k]);
        }
        keep_cart.points = cart.points.clone();
        q.merge(&keep_cart, 1e-9);
        let bore_r = self.piston_radius;
        q.merge(
            &Quad2::square_with_hole([0.0, yp], a, bore_r, n_bore, self.div(self.caliper_bore_wall, 2), BORE),
            1e-9,
        );
        let fill_layers = self.div(0.55 * bore_r, 2);
        q.merge(&Quad2::disk([0.0, yp], bore_r, n_bore, fill_layers, BORE_FILL, BORE_FILL), 1e-9);
        let hole_r = self.guide_pin_radius + self.bushing_thickness;
        for sx in [1.0, -1.0] {
            let bounds = [sx * xp - b, sx * xp + b, boss_y.0, boss_y.1];
            let outer = rect_loop(bounds, n_boss, k1 - k0);
            q.merge(&Quad2::ogrid_around_hole(&outer, [sx * xp, ypn], hole_r, self.div(b - hole_r, 2), BOSS), 1e-9);
        }
        // housing layers: back wall, then bore up to the bosses' front, then up to the front
        let zs_house = join_levels(&[
            levels(st.caliper_back, st.cavity_face, self.div(self.caliper_back_thickness, 2)),
            levels(st.cavity_face, st.boss_front, self.div(st.boss_front - st.cavity_face, 2)),
            levels(st.boss_front, st.housing_front, self.div(st.housing_front - st.boss_front, 1)),
        ]);
        let zh = zs_house.clone();
        let housing = extrude(&q, &zs_house, |tag, c, k| {
            let zm = 0.5 * (zh[k] + zh[k + 1]);
            if tag.region == BORE_FILL && zm > st.cavity_face {
                return false;
            }
            if c[0].abs() > x_clear && zm > st.boss_front {
                return false;
            }
            true
        });
        // bridge over the disc and fingers behind the outer backplate: Cartesian blocks on
        // the bore block's x levels
        let xs_b = levels(-a, a, n_bore);
        let ys_bridge = levels(yp + a, y_top, n_bridge);
        let zs_bridge = join_levels(&[
            levels(st.housing_front, st.outer_backplate_back, self.div(st.outer_backplate_back - st.housing_front, 4)),
            levels(st.outer_backplate_back, st.finger_back, self.div(self.finger_thickness, 2)),
        ]);
        let bridge = extrude(&Quad2::grid(&xs_b, &ys_bridge, CART), &zs_bridge, |_, _, _| true);
        let ys_f = levels(self.finger_bottom_y, yp + a, self.div(yp + a - self.finger_bottom_y, 3));
        let zs_f = levels(st.outer_backplate_back, st.finger_back, self.div(self.finger_thickness, 2));
        let fingers = extrude(&Quad2::grid(&xs_b, &ys_f, CART), &zs_f, |_, _, _| true);
        let mut mesh = concat(&[housing, bridge, fingers]);
        merge_coincident_nodes(&mut mesh, 1e-9);
        let tol = 1e-7;
        // the running clearance: the bore's wall nodes above the cavity face move out by
        // it (the first row of the wall tapers into it), while the cavity face keeps the
        // piston's radius, so the fluid pushes caliper and piston on the same area
        for p in &mut mesh.nodes {
            let (dx, dy) = (p.x, p.y - yp);
            let r = dx.hypot(dy);
            if (r - bore_r).abs() < tol && p.z > st.cavity_face + tol {
                let f = (bore_r + self.piston_clearance) / r;
                p.x = dx * f;
                p.y = yp + dy * f;
            }
        }
        let cavity = mesh.boundary_faces_where(|p, n| {
            (p.z - st.cavity_face).abs() < tol && n.z > 0.99 && (p.x).hypot(p.y - yp) < bore_r
        });
        let bore = mesh.boundary_faces_where(|p, n| {
            let (dx, dy) = (p.x, p.y - yp);
            let d = dx.hypot(dy);
            n.z.abs() < 0.01 && (d - bore_r).abs() < 0.1 * bore_r && (n.x * dx + n.y * dy) / d < -0.9
        });
        let finger = mesh.boundary_faces_where(|p, n| (p.z - st.outer_backplate_back).abs() < tol && n.z < -0.99);
        add_surface(&mut mesh, "cavity", cavity);
        add_surface(&mut mesh, "bore", bore);
        add_surface(&mut mesh, "finger_face", finger);
        for (k, sx) in [(1, 1.0), (2, -1.0)] {
            let hole = mesh.nodes_where(|p| ((p.x - sx * xp).hypot(p.y - ypn) - hole_r).abs() < 1e-7);
            mesh.node_sets.insert(format!("bushing_hole_{k}"), hole);
        }
        let acc = Point::new(self.accelerometer_x, self.accelerometer_y, st.caliper_back);
        if let Some(n) = mesh.nearest_node(acc) {
            mesh.node_sets.insert("accelerometer".into(), vec![n]);
        }
        mesh
    }

    /// The anchor bracket: two arms with the abutment faces for the backplate ears, each
    /// bridged over the disc rim and holding a guide pin in a threaded blind hole, joined
    /// by a beam on the inboard side.
    pub fn anchor(&self) -> PartMesh {
        const CART: u32 = 0;
        const HOLE: u32 = 1;
        const FILL: u32 = 2;
        let st = self.stack();
        let (xi, xo) = (self.anchor_arm_inner_x, self.anchor_arm_outer_x);
        let (xp, ypn) = (self.guide_pin_x, self.guide_pin_y);
        let h = self.pin_hole_half();
        let n_hole = 2 * self.div(h, 1);
        let side_levels =
            |lo: f64, hi: f64| if hi - lo > 1e-9 { levels(lo, hi, self.div(hi - lo, 1)) } else { vec![lo] };
        let pos = join_levels(&[side_levels(xi, xp - h), levels(xp - h, xp + h, n_hole), side_levels(xp + h, xo)]);
        let neg: Vec<f64> = pos.iter().rev().map(|x| -x).collect();
        let xs = join_levels(&[neg, levels(-xi, xi, self.div(2.0 * xi, 4)), pos]);
        let ys = join_levels(&[
            levels(
                self.anchor_bottom_y,
                self.anchor_beam_top_y,
                self.div(self.anchor_beam_top_y - self.anchor_bottom_y, 2),
            ),
            side_levels(self.anchor_beam_top_y, ypn - h),
            levels(ypn - h, ypn + h, n_hole),
            side_levels(ypn + h, self.anchor_bridge_bottom_y),
            levels(
                self.anchor_bridge_bottom_y,
                self.anchor_top_y,
                self.div(self.anchor_top_y - self.anchor_bridge_bottom_y, 2),
            ),
        ]);
        let cart = Quad2::grid(&xs, &ys, CART);
        let mut keep = Quad2 { points: cart.points.clone(), ..Default::default() };
        for (k, quad) in cart.quads.iter().enumerate() {
            let c = cart.centroid(k);
            let in_hole = (c[0].abs() - xp).abs() < h && (c[1] - ypn).abs() < h;
            let beam = c[0].abs() < xi && c[1] < self.anchor_beam_top_y;
            let arm = c[0].abs() > xi;
            if !in_hole && (beam || arm) {
                keep.quads.push(*quad);
                keep.tags.push(cart.tags[k]);
            }
        }
        let mut q = Quad2::default();
        q.merge(&keep, 1e-9);
        let rp = self.guide_pin_radius;
        for sx in [1.0, -1.0] {
            q.merge(&Quad2::square_with_hole([sx * xp, ypn], h, rp, n_hole, self.div(h - rp, 2), HOLE), 1e-9);
            q.merge(&Quad2::disk([sx * xp, ypn], rp, n_hole, self.div(0.55 * rp, 1), FILL, FILL), 1e-9);
        }
        let thread_end = st.anchor_in + self.thread_depth;
        let clear = self.anchor_disc_clearance;
        let beam_end = st.anchor_in + self.anchor_beam_thickness;
        let mut cuts = self.anchor_cuts();
        cuts.dedup_by(|p, q| (*p - *q).abs() < 1e-6);
        let zs =
            join_levels(&cuts.windows(2).map(|w| levels(w[0], w[1], self.div(w[1] - w[0], 1))).collect::<Vec<_>>());
        let zs2 = zs.clone();
        let bridge_y = self.anchor_bridge_bottom_y;
        let beam_top = self.anchor_beam_top_y;
        let mut mesh = extrude(&q, &zs, |tag, c, k| {
            let zm = 0.5 * (zs2[k] + zs2[k + 1]);
            if tag.region == FILL && zm < thread_end {
                return false;
            }
            if c[0].abs() < xi && c[1] < beam_top {
                return zm < beam_end;
            }
            if zm > st.disc_in - clear && zm < st.disc_out + clear {
                return c[1] > bridge_y;
            }
            true
        });
        merge_coincident_nodes(&mut mesh, 1e-9);
        for (k, sx) in [(1, 1.0), (2, -1.0)] {
            let hole =
                mesh.nodes_where(|p| ((p.x - sx * xp).hypot(p.y - ypn) - rp).abs() < 1e-7 && p.z < thread_end + 1e-7);
            let faces = mesh.boundary_faces_where(|p, n| {
                let (dx, dy) = (p.x - sx * xp, p.y - ypn);
                let d = dx.hypot(dy);
                (d < rp * 1.01)
                    && p.z < thread_end + 1e-7
                    && ((n.x * dx + n.y * dy) / d < -0.9 || (n.z < -0.99 && (p.z - thread_end).abs() < 1e-7))
            });
            mesh.node_sets.insert(format!("pin_hole_{k}"), hole);
            add_surface(&mut mesh, &format!("pin_hole_{k}"), faces);
        }
        let mut holes: Vec<usize> =
            mesh.node_sets["pin_hole_1"].iter().chain(&mesh.node_sets["pin_hole_2"]).copied().collect();
        holes.sort_unstable();
        mesh.node_sets.insert("pin_holes".into(), holes);
        let beta = self.backplate_half_arc();
        let ym = 0.5 * (self.ear_inner_radius + self.ear_outer_radius) * beta.cos();
        for (pad, z0, z1) in [
            ("inner", st.inner_backplate_back, st.inner_lining_back),
            ("outer", st.outer_lining_back, st.outer_backplate_back),
        ] {
            for (name, sx) in [("leading", 1.0), ("trailing", -1.0)] {
                let target = Point::new(sx * xi, ym, 0.5 * (z0 + z1));
                let face = mesh.nodes_where(|p| (p.x - sx * xi).abs() < 1e-7);
                let best = face
                    .into_iter()
                    .min_by(|&a, &b| (mesh.nodes[a] - target).norm().total_cmp(&(mesh.nodes[b] - target).norm()));
                if let Some(n) = best {
                    mesh.node_sets.insert(format!("spring_{pad}_{name}"), vec![n]);
                }
            }
        }
        mesh
    }

    /// Guide pin `k` (1 leading at +X, 2 trailing): a solid cylinder from the bottom of its
    /// threaded hole in the anchor arm, through the caliper boss, to just behind it.
    pub fn guide_pin(&self, k: usize) -> PartMesh {
        let st = self.stack();
        let sx = if k == 1 { 1.0 } else { -1.0 };
        let c = [sx * self.guide_pin_x, self.guide_pin_y];
        let rp = self.guide_pin_radius;
        let n_hole = 2 * self.div(self.pin_hole_half(), 1);
        let q = Quad2::disk(c, rp, n_hole, self.div(0.55 * rp, 1), 0, 0);
        let z_end = st.caliper_back - self.pin_overhang;
        let thread_end = st.anchor_in + self.thread_depth;
        let zs = join_levels(&[
            levels(z_end, st.caliper_back, self.div(self.pin_overhang, 1)),
            levels(st.caliper_back, st.boss_front, self.div(st.boss_front - st.caliper_back, 3)),
            levels(st.boss_front, st.anchor_in, self.div(self.boss_gap, 1)),
            levels(st.anchor_in, thread_end, self.div(self.thread_depth, 2)),
        ]);
        let mut mesh = extrude(&q, &zs, |_, _, _| true);
        let tol = 1e-7;
        let thread = mesh.boundary_faces_where(|p, n| {
            let (dx, dy) = (p.x - c[0], p.y - c[1]);
            let d = dx.hypot(dy);
            (p.z > st.anchor_in - tol && n.z.abs() < 0.01 && (n.x * dx + n.y * dy) / d > 0.9)
                || (n.z > 0.99 && (p.z - thread_end).abs() < tol)
        });
        add_surface(&mut mesh, "thread", thread);
        let bush = mesh.nodes_where(|p| {
            ((p.x - c[0]).hypot(p.y - c[1]) - rp).abs() < 1e-7
                && p.z > st.caliper_back - tol
                && p.z < st.boss_front + tol
        });
        mesh.node_sets.insert("bushing".into(), bush);
        mesh.node_sets.insert("all".into(), (0..mesh.nodes.len()).collect());
        let centre = Point::new(c[0], c[1], 0.5 * (st.caliper_back + st.boss_front));
        if let Some(n) = mesh.nearest_node(centre) {
            mesh.node_sets.insert("bushing_centre".into(), vec![n]);
        }
        mesh
    }

    /// Centre of bolt hole `k` (1-based) at the hat top's mid-plane.
    pub fn bolt_hole_centre(&self, k: usize) -> Point {
        let a = FRAC_PI_2 + 2.0 * PI * (k as f64 - 0.5) / self.bolt_count as f64;
        let st = self.stack();
        Point::new(
            self.bolt_circle_radius * a.cos(),
            self.bolt_circle_radius * a.sin(),
            st.hat_top - 0.5 * self.hat_top_thickness,
        )
    }

    /// Where bushing `k` sits: on guide pin `k`'s axis, mid-way along the caliper boss.
    pub fn bushing_centre(&self, k: usize) -> Point {
        let st = self.stack();
        let sx = if k == 1 { 1.0 } else { -1.0 };
        Point::new(sx * self.guide_pin_x, self.guide_pin_y, 0.5 * (st.caliper_back + st.boss_front))
    }
}

fn add_surface(mesh: &mut PartMesh, name: &str, faces: Vec<super::Face>) {
    let nodes = mesh.nodes_of_faces(&faces);
    mesh.node_sets.insert(name.to_string(), nodes);
    mesh.surfaces.insert(name.to_string(), faces);
}

/// Joins meshes into one (nodes renumbered, no merging).
fn concat(meshes: &[PartMesh]) -> PartMesh {
    let mut out = PartMesh::default();
    for m in meshes {
        let off = out.nodes.len();
        out.nodes.extend_from_slice(&m.nodes);
        for e in &m.elements {
            let mut e2 = *e;
            for v in e2.nodes.iter_mut() {
                *v += off;
            }
            out.elements.push(e2);
        }
    }
    out
}

fn gcd(a: u128, b: u128) -> u128 {
    if b == 0 {
        a
    } else {
        gcd(b, a % b)
    }
}

/// The least common multiple (of counts below 2^64: no overflow).
fn lcm(a: u128, b: u128) -> u128 {
    if a == 0 || b == 0 {
        0
    } else {
        a / gcd(a, b) * b
    }
}
