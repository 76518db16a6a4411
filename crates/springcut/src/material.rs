//! What a body is made of, in two forms: physical (Young's modulus, Poisson's ratio, density,
//! viscosity: the same object at any spacing) or the lattice form (spring constants per family
//! in N/m, for those who tune the lattice itself), and the spring constants, volume stiffness
//! and masses the kernels use, derived from either at a given spacing.
//!
//! The derivation (docs/materials.md has it in full). A link of stiffness k and rest length L
//! along the unit vector n adds k·L²·nᵢnⱼnₖnₗ / p³ to the elastic tensor of a simple cubic
//! lattice of spacing p. Summed over the 24 slots: C₁₁ = (k_struct + 2 k_shear + 4 k_bend) / p and
//! C₁₂ = C₄₄ = k_shear / p. The springs alone are isotropic when k_struct + 4 k_bend = k_shear,
//! and then λ = μ = k_shear / p: Poisson's ratio 1/4 (the Cauchy relation of central forces).
//! The rest of λ, λ − μ, comes from a volume term per lattice cell, κ·V₀·(J − 1)² / 2 with
//! J = det F at the cell's centre (`shaders/volume_forces.wgsl`), which adds κ to λ and nothing
//! to μ. So for E and ν: μ = E / (2(1 + ν)), λ = E·ν / ((1 + ν)(1 − 2ν)), k_shear = μ·p, k_struct
//! = μ·p / 2, k_bend = μ·p / 8 and κ = λ − μ, which is ≥ 0 exactly when ν ≥ 1/4.

use serde::Deserialize;

use crate::error::Error;
use crate::lattice::Family;

/// Spring stiffness per family, in N/m.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stiffness {
    /// Axis neighbours.
    pub structural: f32,
    /// Face diagonals.
    pub shear: f32,
    /// Second neighbours along the axes.
    pub bend: f32,
}

impl Stiffness {
    /// Stiffness of one family.
    pub fn of(&self, family: Family) -> f32 {
        match family {
            Family::Structural => self.structural,
            Family::Shear => self.shear,
            Family::Bend => self.bend,
        }
    }
}

/// A linear elastic material in SI units, spacing-independent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Elastic {
    /// Young's modulus E, Pa.
    pub youngs_modulus: f32,
    /// Poisson's ratio ν, in [`Elastic::POISSON_RANGE`].
    pub poisson_ratio: f32,
    /// Density ρ, kg/m³.
    pub density: f32,
    /// Kelvin–Voigt viscosity η, Pa·s: every link's damping is its stiffness × η / E, and the
    /// volume term's the same, so the damping, like the stiffness, follows the spacing.
    pub viscosity: f32,
}

impl Elastic {
    /// The Poisson's ratios supported: 1/4 is the springs' own (Cauchy) value; above it the
    /// volume term supplies the rest of λ. Below 1/4 the volume term would need a negative
    /// stiffness, which the lattice's short-wavelength modes do not survive.
    pub const POISSON_RANGE: std::ops::RangeInclusive<f32> = 0.25..=0.45;

    /// Shear modulus μ = E / (2(1 + ν)), Pa.
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus as f64 / (2.0 * (1.0 + self.poisson_ratio as f64))
    }

    /// Lamé's first parameter λ = E·ν / ((1 + ν)(1 − 2ν)), Pa.
    pub fn lame_lambda(&self) -> f64 {
        let (e, nu) = (self.youngs_modulus as f64, self.poisson_ratio as f64);
        e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    }

    /// The volume term's modulus κ = λ − μ = E(4ν − 1) / (2(1 + ν)(1 − 2ν)), Pa: in this form
    /// exactly 0 at ν = 1/4 (the difference of λ and μ computed apart would leave a rounding
    /// residue), negative below (refused by validation), and clamped at 0 here.
    pub fn volume_modulus(&self) -> f64 {
        let (e, nu) = (self.youngs_modulus as f64, self.poisson_ratio as f64);
        (e * (4.0 * nu - 1.0) / (2.0 * (1.0 + nu) * (1.0 - 2.0 * nu))).max(0.0)
    }

    /// Speed of a longitudinal wave in a thin bar, √(E/ρ), m/s.
    pub fn bar_wave_speed(&self) -> f64 {
        (self.youngs_modulus as f64 / self.density as f64).sqrt()
    }

    /// Checks every field; `path` prefixes the field names in errors (e.g. `body[0]`).
    pub fn validate(&self, path: &str) -> Result<(), Error> {
        let positive = |v: f32, field: &str, unit: &str| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::field(
                    format!("{path}.{field}"),
                    format!("must be a positive finite value in {unit}, got {v}"),
                ))
            }
        };
        positive(self.youngs_modulus, "youngs_modulus", "Pa")?;
        positive(self.density, "density", "kg/m³")?;
        let nu = self.poisson_ratio;
        if !(nu.is_finite() && Self::POISSON_RANGE.contains(&nu)) {
            return Err(Error::field(
                format!("{path}.poisson_ratio"),
                format!(
                    "must lie in {} ..= {} (the lattice's springs give 1/4, its volume term up to {}), got {nu}",
                    Self::POISSON_RANGE.start(),
                    Self::POISSON_RANGE.end(),
                    Self::POISSON_RANGE.end()
                ),
            ));
        }
        let eta = self.viscosity;
        if !(eta.is_finite() && eta >= 0.0) {
            return Err(Error::field(
                format!("{path}.viscosity"),
                format!("must be a finite viscosity >= 0 in Pa·s, got {eta}"),
            ));
        }
        Ok(())
    }
}

/// What a body is made of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Material {
    /// The lattice form: spring constants per family and one axial damping coefficient, the
    /// same at any spacing (so the object changes with it); every particle weighs the body's
    /// [`Mass`](crate::Mass).
    Lattice {
        /// Per-family stiffness in N/m.
        stiffness: Stiffness,
        /// Axial damping coefficient in N·s/m: force along a link from the relative velocity of
        /// its ends, the same for all families.
        damping: f32,
    },
    /// The physical form: E, ν, ρ and η, turned into springs, a volume term and masses at the
    /// body's spacing ([`Material::constants`]).
    Elastic(Elastic),
}

/// Density of the presets, kg/m³ (water, and most soft tissue within a few percent).
const PRESET_DENSITY: f32 = 1000.0;

/// The [`Material::soft`] preset, also what [`LatticeForm::elastic_form`] falls back on.
const SOFT: Elastic =
    Elastic { youngs_modulus: 5.0e5, poisson_ratio: 0.25, density: PRESET_DENSITY, viscosity: 1000.0 };

impl Material {
    /// Stiff enough that cut pieces keep shape and position: E = 10 MPa (at 2.5 MPa the halves
    /// of the cut demo slid 21 and 28 mm apart on release; at 10 MPa 2.4 and 2.8 mm), the same
    /// retardation time η/E = 0.4 ms as the other presets' order.
    pub const fn rigid() -> Self {
        Self::elastic(1.0e7, 0.25, PRESET_DENSITY).with_viscosity(4.0e3)
    }

    /// Keeps its shape, moves freely: E = 0.5 MPa. η/E = 2 ms: at 0.5 ms (Kelvin–Voigt damps a
    /// mode at τω²/2, its slowest ones least) the dropped cube-drop cube still rang at 0.06 J
    /// after 30 s and never fell asleep; at 2 ms it sleeps within 10 s.
    pub const fn soft() -> Self {
        Self::Elastic(SOFT)
    }

    /// Slumps under its own weight: E = 25 kPa.
    pub const fn very_soft() -> Self {
        Self::elastic(2.5e4, 0.25, PRESET_DENSITY).with_viscosity(50.0)
    }

    /// Silicone rubber, SYLGARD 184 (10 : 1, cured at 25 °C): E = 1.32 MPa (Johnston et al. 2014),
    /// ρ = 1030 kg/m³ (Dow's datasheet). Its real ν is close to 0.5 (nearly incompressible); the
    /// preset uses 0.45, the most the lattice supports. η = 660 Pa·s (τ = η/E = 0.5 ms) is a
    /// damping chosen for settling, not a measured value. docs/materials.md has the sources.
    pub const fn silicone() -> Self {
        Self::elastic(1.32e6, 0.45, 1030.0).with_viscosity(660.0)
    }

    /// A gelatin gel of 20 parts water to 1 of gelatin powder, a soft-tissue phantom (brain-like
    /// softness): E = 4.34 kPa (Bonavia 2025, instantaneous compression modulus), ρ = 1000 kg/m³
    /// (the gel is 95 % water). Gels are nearly incompressible (ν ≈ 0.5); the preset uses 0.45.
    /// η = 8.7 Pa·s (τ = 2 ms) is a damping chosen for settling, not a measured value.
    pub const fn gelatin() -> Self {
        Self::elastic(4.34e3, 0.45, 1000.0).with_viscosity(8.7)
    }

    /// Young's modulus (Pa), Poisson's ratio and density (kg/m³), without viscosity; checked
    /// when the body is ([`Elastic::POISSON_RANGE`]).
    pub const fn elastic(youngs_modulus: f32, poisson_ratio: f32, density: f32) -> Self {
        Self::Elastic(Elastic { youngs_modulus, poisson_ratio, density, viscosity: 0.0 })
    }

    /// The same material with Kelvin–Voigt viscosity η (Pa·s); a lattice material is returned
    /// unchanged (its damping is [`Material::Lattice::damping`]).
    pub const fn with_viscosity(self, viscosity: f32) -> Self {
        match self {
            Self::Elastic(e) => Self::Elastic(Elastic { viscosity, ..e }),
            lattice => lattice,
        }
    }

    /// The lattice form: any stiffness and damping.
    pub const fn custom(stiffness: Stiffness, damping: f32) -> Self {
        Self::Lattice { stiffness, damping }
    }

    /// The preset names [`Material::from_str`](std::str::FromStr) accepts.
    pub const PRESETS: &'static [&'static str] = &["rigid", "soft", "very-soft", "silicone", "gelatin"];

    /// A preset by its scene-file name (one of [`Material::PRESETS`]).
    pub fn preset(name: &str) -> Option<Self> {
        name.parse().ok()
    }

    /// The same material with every link's stiffness × `stiffness` and every damping ×
    /// `damping` (an elastic material's E and η scaled).
    pub fn scaled(self, stiffness: f32, damping: f32) -> Self {
        match self {
            Self::Lattice { stiffness: s, damping: c } => Self::custom(
                Stiffness {
                    structural: s.structural * stiffness,
                    shear: s.shear * stiffness,
                    bend: s.bend * stiffness,
                },
                c * damping,
            ),
            Self::Elastic(e) => Self::Elastic(Elastic {
                youngs_modulus: e.youngs_modulus * stiffness,
                viscosity: e.viscosity * damping,
                ..e
            }),
        }
    }

    /// The physical parameters, for an elastic material.
    pub fn as_elastic(&self) -> Option<&Elastic> {
        match self {
            Self::Elastic(e) => Some(e),
            Self::Lattice { .. } => None,
        }
    }

    /// Spring constants, volume term and mass of an interior particle at spacing `p`, in f64.
    /// `mass` is the lattice form's particle mass (ignored by an elastic material, whose mass
    /// is its density × p³).
    pub fn constants(&self, p: f32, lattice_mass: f64) -> LatticeConstants {
        match *self {
            Self::Lattice { stiffness, damping } => LatticeConstants {
                stiffness: Family::ALL.map(|f| stiffness.of(f) as f64),
                damping: [damping as f64; 3],
                volume_stiffness: 0.0,
                volume_damping: 0.0,
                particle_mass: lattice_mass,
                weighted: false,
            },
            Self::Elastic(e) => {
                let p = p as f64;
                let mu = e.shear_modulus();
                let kappa = e.volume_modulus();
                let stiffness = [mu * p / 2.0, mu * p, mu * p / 8.0];
                let tau = e.viscosity as f64 / e.youngs_modulus as f64;
                let cell = p * p * p;
                LatticeConstants {
                    stiffness,
                    damping: stiffness.map(|k| k * tau),
                    volume_stiffness: kappa * cell,
                    volume_damping: kappa * tau * cell,
                    particle_mass: e.density as f64 * cell,
                    weighted: true,
                }
            }
        }
    }
}

/// What the kernels use for one body, derived from its [`Material`] at its spacing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatticeConstants {
    /// Stiffness per family (structural, shear, bend) of a link with its full share of cells, N/m.
    pub stiffness: [f64; 3],
    /// Axial damping per family, N·s/m.
    pub damping: [f64; 3],
    /// κ·V₀ of each cell, J: the cell's energy is `volume_stiffness`·(J − 1)² / 2.
    pub volume_stiffness: f64,
    /// The volume term's damping, J·s: its pressure adds `volume_damping`·dJ/dt.
    pub volume_damping: f64,
    /// Mass of a particle with all 8 of its cells, kg.
    pub particle_mass: f64,
    /// Whether links and masses are weighed by the cells they border
    /// ([`Lattice::link_weight`](crate::Lattice::link_weight),
    /// [`Lattice::mass_weight`](crate::Lattice::mass_weight)): true for elastic materials, so that
    /// a body of size s is the continuum [0, s] and weighs ρ·s_x·s_y·s_z.
    pub weighted: bool,
}

/// A material in the lattice form as the physical one reads at a spacing: the spring constants,
/// one damping and the mass per particle. The two forms do not say the same things, so a switch
/// keeps what the other form can say: [`Elastic::lattice_form`] loses the volume term (ν above
/// 1/4) and the boundary weights, [`LatticeForm::elastic_form`] reads the springs isotropically
/// (ν = 1/4, their own).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LatticeForm {
    /// Per-family stiffness in N/m.
    pub stiffness: Stiffness,
    /// Axial damping in N·s/m, the same for all families.
    pub damping: f32,
    /// Mass of one particle in kg; `None` where the body's mass is not given per particle (a
    /// total mass), so that the elastic form cannot read a density from it.
    pub particle_mass: Option<f32>,
}

impl Elastic {
    /// The lattice form at spacing `p`: the spring constants of an interior link, one damping
    /// (the shear family's, k_shear·η/E) and ρ·p³ per particle.
    pub fn lattice_form(&self, p: f32) -> LatticeForm {
        let c = Material::Elastic(*self).constants(p, 0.0);
        let k = |f: Family| c.stiffness[f as usize] as f32;
        LatticeForm {
            stiffness: Stiffness { structural: k(Family::Structural), shear: k(Family::Shear), bend: k(Family::Bend) },
            damping: c.damping[Family::Shear as usize] as f32,
            particle_mass: Some(c.particle_mass as f32),
        }
    }
}

impl LatticeForm {
    /// The lattice material itself.
    pub fn material(&self) -> Material {
        Material::custom(self.stiffness, self.damping)
    }

    /// The physical form at spacing `p`: the shear springs read as μ = k_shear / p (exact for
    /// the isotropic lattice, where C₄₄ = k_shear / p), so E = 2.5·μ at ν = 1/4; ρ = the
    /// particle mass / p³ and η = E × the damping / k_shear. What cannot be read so (no shear
    /// springs, no mass per particle) comes from the [`Material::soft`] preset.
    pub fn elastic_form(&self, p: f32) -> Elastic {
        let mut e = SOFT;
        let usable = |v: f32| v.is_finite() && v > 0.0;
        let mu = self.stiffness.shear / p;
        if usable(mu) && usable(2.5 * mu) {
            e.youngs_modulus = 2.5 * mu;
            e.poisson_ratio = 0.25;
            let eta = e.youngs_modulus * self.damping / self.stiffness.shear;
            if eta.is_finite() && eta >= 0.0 {
                e.viscosity = eta;
            }
        }
        if let Some(m) = self.particle_mass
            && usable(m / (p * p * p))
        {
            e.density = m / (p * p * p);
        }
        e
    }
}

impl std::str::FromStr for Material {
    type Err = crate::error::ParseNameError;

    /// A preset by its scene-file name: `rigid`, `soft`, `very-soft` (also `very_soft`),
    /// `silicone`, `gelatin`.
    fn from_str(name: &str) -> Result<Self, Self::Err> {
        match name {
            "rigid" => Ok(Self::rigid()),
            "soft" => Ok(Self::soft()),
            "very-soft" | "very_soft" => Ok(Self::very_soft()),
            "silicone" => Ok(Self::silicone()),
            "gelatin" => Ok(Self::gelatin()),
            _ => Err(crate::error::ParseNameError::new("material preset", name, Self::PRESETS)),
        }
    }
}

impl Default for Material {
    fn default() -> Self {
        Self::soft()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The elastic tensor of the lattice, summed link by link from the constants (independently
    /// of the closed forms above): C_ijkl = Σ k·L²·nᵢnⱼnₖnₗ / p³ over one end of every link, plus
    /// κ·δᵢⱼδₖₗ / p³ from the volume term.
    fn tensor(c: &LatticeConstants, p: f64) -> (f64, f64, f64) {
        let (mut c11, mut c12, mut c44) = (0.0, 0.0, 0.0);
        for (k, o) in crate::lattice::OFFSETS.iter().enumerate().step_by(2) {
            let d = glam::DVec3::new(o[0] as f64, o[1] as f64, o[2] as f64) * p;
            let l2 = d.length_squared();
            let n = d / l2.sqrt();
            let w = c.stiffness[crate::lattice::family(k) as usize] * l2 / (p * p * p);
            c11 += w * n.x.powi(4);
            c12 += w * n.x * n.x * n.y * n.y;
            c44 += w * n.x * n.x * n.y * n.y;
        }
        let kappa = c.volume_stiffness / (p * p * p);
        (c11 + kappa, c12 + kappa, c44)
    }

    #[test]
    fn elastic_constants_are_isotropic_with_the_given_e_and_nu() {
        for nu in [0.25f32, 0.3, 0.4, 0.45] {
            for p in [0.01f32, 0.1, 0.37] {
                let m = Material::elastic(1.0e6, nu, 1200.0);
                let e = *m.as_elastic().unwrap();
                let (c11, c12, c44) = tensor(&m.constants(p, 0.0), p as f64);
                let (mu, lambda) = (e.shear_modulus(), e.lame_lambda());
                let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * b.abs().max(1.0);
                assert!(close(c44, mu) && close(c12, lambda) && close(c11, lambda + 2.0 * mu), "ν {nu}, p {p}");
                // Isotropy: C11 − C12 = 2 C44; and E, ν back from the tensor.
                assert!(close(c11 - c12, 2.0 * c44));
                let (l, u) = (c12, c44);
                assert!(close(u * (3.0 * l + 2.0 * u) / (l + u), 1.0e6));
                assert!(close(l / (2.0 * (l + u)), nu as f64));
            }
        }
    }

    #[test]
    fn elastic_mass_and_damping_follow_the_spacing() {
        let m = Material::elastic(2.0e5, 0.3, 900.0).with_viscosity(40.0);
        let (a, b) = (m.constants(0.2, 0.0), m.constants(0.1, 0.0));
        assert!((a.particle_mass / b.particle_mass - 8.0).abs() < 1e-9);
        for f in 0..3 {
            assert!((a.stiffness[f] / b.stiffness[f] - 2.0).abs() < 1e-9);
            assert!((a.damping[f] / a.stiffness[f] - 40.0 / 2.0e5).abs() < 1e-15);
        }
    }

    #[test]
    fn every_preset_parses_by_its_name_and_is_a_valid_physical_material() {
        for name in Material::PRESETS {
            let m: Material = name.parse().unwrap_or_else(|e| panic!("{name}: {e}"));
            let e = m.as_elastic().unwrap_or_else(|| panic!("{name} is physical"));
            e.validate(name).unwrap();
            assert!(e.viscosity > 0.0, "{name} settles: it has damping");
        }
        let err = "foam".parse::<Material>().unwrap_err().to_string();
        assert!(Material::PRESETS.iter().all(|p| err.contains(p)), "{err}");
    }

    #[test]
    fn the_real_material_presets_carry_their_sources_values() {
        // docs/materials.md: SYLGARD 184 (Johnston et al. 2014), gelatin 20:1 (Bonavia 2025).
        let silicone = *Material::silicone().as_elastic().unwrap();
        assert_eq!((silicone.youngs_modulus, silicone.density, silicone.poisson_ratio), (1.32e6, 1030.0, 0.45));
        let gelatin = *Material::gelatin().as_elastic().unwrap();
        assert_eq!((gelatin.youngs_modulus, gelatin.density, gelatin.poisson_ratio), (4.34e3, 1000.0, 0.45));
        // ν = 0.45 needs the volume term: κ = λ − μ > 0.
        let c = Material::silicone().constants(0.01, 0.0);
        assert!(c.volume_stiffness > 0.0 && c.weighted);
        // A ν = 1/4 preset has none.
        assert_eq!(Material::rigid().constants(0.01, 0.0).volume_stiffness, 0.0);
    }

    /// E = 2.5 MPa, ν = 1/4: μ = 1 MPa, so at p = 0.05 m k_shear = μp = 5e4 N/m; the elastic
    /// form reads E, ρ and η back; springs without shear and no particle mass read as `soft`.
    #[test]
    fn the_lattice_form_reads_back_as_the_elastic_material() {
        let e = *Material::elastic(2.5e6, 0.25, 1000.0).with_viscosity(1e3).as_elastic().unwrap();
        let form = e.lattice_form(0.05);
        let s = form.stiffness;
        assert_eq!((s.structural, s.shear, s.bend), (2.5e4, 5.0e4, 6.25e3));
        assert!((form.damping - 5.0e4 * 4.0e-4).abs() < 1e-3, "{}", form.damping);
        assert_eq!(form.particle_mass, Some(1000.0 * 0.05f32.powi(3)));
        let back = form.elastic_form(0.05);
        let close = |x: f32, y: f32| (x - y).abs() <= 1e-5 * y.abs();
        assert!(close(back.youngs_modulus, e.youngs_modulus) && close(back.density, e.density), "{back:?}");
        assert!(close(back.viscosity, e.viscosity) && back.poisson_ratio == 0.25, "{back:?}");
        let odd = LatticeForm {
            stiffness: Stiffness { structural: 1e4, shear: 0.0, bend: 0.0 },
            damping: 5.0,
            particle_mass: None,
        };
        assert_eq!(Material::Elastic(odd.elastic_form(0.05)), Material::soft());
    }

    #[test]
    fn bad_elastic_fields_name_the_field_and_range() {
        for (e, nu, rho, eta, field) in [
            (0.0, 0.3, 1000.0, 0.0, "youngs_modulus"),
            (f32::NAN, 0.3, 1000.0, 0.0, "youngs_modulus"),
            (1e5, 0.2, 1000.0, 0.0, "poisson_ratio"),
            (1e5, 0.5, 1000.0, 0.0, "poisson_ratio"),
            (1e5, 0.3, -1.0, 0.0, "density"),
            (1e5, 0.3, 1000.0, f32::INFINITY, "viscosity"),
        ] {
            let m = Elastic { youngs_modulus: e, poisson_ratio: nu, density: rho, viscosity: eta };
            let err = m.validate("body[0]").unwrap_err().to_string();
            assert!(err.contains(&format!("body[0].{field}")), "{err}");
            if field == "poisson_ratio" {
                assert!(err.contains("0.25") && err.contains("0.45"), "{err}");
            }
        }
    }
}
