//! # fdem-plugins
//!
//! The built-in laws of fdem, one file each, every one registered by name in
//! [`register`] (bevy-style: the crate adds what it brings). Defaults are the reference
//! quartz-sand parameters of the project's physics notes (SI units).
//!
//! | seam | names |
//! | --- | --- |
//! | solid | `linear_elastic`, `st_venant_kirchhoff` |
//! | cohesive | `bilinear` |
//! | initiation | `max_nominal_stress`, `quadratic_nominal_stress` |
//! | mixed mode | `bk`, `power_law` |
//! | contact | `penalty_coulomb` |
//! | breakage | `stress`, `max_elastic_energy` |
//! | extrinsic cohesive | `linear_softening` |

pub mod bilinear;
pub mod breakage;
pub mod contact;
pub mod elastic;
pub mod initiation;
pub mod linear_softening;
pub mod mixed_mode;

use fdem_core::laws::{
    BreakageCriterion, CohesiveLaw, ContactLaw, ExtrinsicLaw, InitiationCriterion, MixedModeRule,
    Registry, SolidLaw,
};

/// Add every built-in law to `reg`.
pub fn register(reg: &mut Registry) {
    reg.add_builtin::<dyn SolidLaw, elastic::LinearElastic>();
    reg.add_builtin::<dyn SolidLaw, elastic::StVenantKirchhoff>();
    reg.add_builtin::<dyn CohesiveLaw, bilinear::Bilinear>();
    reg.add_builtin::<dyn InitiationCriterion, initiation::MaxNominalStress>();
    reg.add_builtin::<dyn InitiationCriterion, initiation::QuadraticNominalStress>();
    reg.add_builtin::<dyn MixedModeRule, mixed_mode::Bk>();
    reg.add_builtin::<dyn MixedModeRule, mixed_mode::PowerLaw>();
    reg.add_builtin::<dyn ContactLaw, contact::PenaltyCoulomb>();
    reg.add_builtin::<dyn BreakageCriterion, breakage::StressCriterion>();
    reg.add_builtin::<dyn BreakageCriterion, breakage::MaxElasticEnergy>();
    reg.add_builtin::<dyn ExtrinsicLaw, linear_softening::LinearSoftening>();
}

/// A registry holding the built-in laws.
pub fn builtin_registry() -> Registry {
    let mut reg = Registry::new();
    register(&mut reg);
    reg
}
