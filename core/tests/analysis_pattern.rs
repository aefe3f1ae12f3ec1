//! Fracture-pattern classes on constructed fragment sets, at and across every boundary
//! of the default rule (f_main = 0.1, f_chip = 0.9, f_debris = 1e-3). With V0 = 1 the
//! fractions are the volumes themselves, so the boundaries are hit exactly.

use fdem_core::analysis::pattern::{classify, PatternClass, PatternRule};
use PatternClass::*;

fn class(v: &[f64]) -> PatternClass {
    classify(v, 1.0, &PatternRule::default()).unwrap().class
}

#[test]
fn every_class() {
    assert_eq!(class(&[1.0]), Intact);
    assert_eq!(class(&[0.95, 0.03, 0.02]), Chipping);
    assert_eq!(class(&[0.55, 0.40, 0.05]), TwoMainFragments);
    assert_eq!(class(&[0.4, 0.3, 0.2, 0.1]), ThreeOrMoreMainFragments);
    // Pulverised: twenty pieces of 5 %.
    assert_eq!(class(&[0.05; 20]), NoMainFragment);
    // Local crushing: the body is the only main fragment but lost 30 % to fines.
    let mut v = vec![0.7];
    v.extend([0.01; 30]);
    assert_eq!(class(&v), NoMainFragment);
}

#[test]
fn boundaries() {
    // f_main: a fragment of exactly 0.1 is main.
    assert_eq!(class(&[0.85, 0.1, 0.05]), TwoMainFragments);
    assert_eq!(class(&[0.85, 0.0999, 0.0501]), NoMainFragment);
    // Fractions summing to 0.2 only (most elements deleted): the one main fragment keeps
    // 10 % < f_chip, so the grain counts as crushed, not chipped.
    assert_eq!(class(&[0.1, 0.05, 0.05]), NoMainFragment);
    // f_chip: exactly 0.9 is chipping, just below is local crushing.
    assert_eq!(class(&[0.9, 0.05, 0.05]), Chipping);
    assert_eq!(class(&[0.8999, 0.0501, 0.05]), NoMainFragment);
    // f_debris: detached 1e-3 is chipping, just below is intact.
    assert_eq!(class(&[0.999, 0.001]), Chipping);
    assert_eq!(class(&[0.9995, 0.0005]), Intact);
    // Largest just below f_main: no main fragment.
    assert_eq!(class(&[0.0999; 10]), NoMainFragment);
    // Three main fragments at the threshold exactly.
    assert_eq!(class(&[0.7, 0.1, 0.1, 0.1]), ThreeOrMoreMainFragments);
}

#[test]
fn report_numbers_and_order_independence() {
    let v = [0.02, 0.55, 0.03, 0.40];
    let r = classify(&v, 1.0, &PatternRule::default()).unwrap();
    assert_eq!(r.class, TwoMainFragments);
    assert_eq!(r.n_fragments, 4);
    assert_eq!(r.n_main, 2);
    assert_eq!(r.largest_fraction, 0.55);
    // 0.40 + 0.03 + 0.02, summed largest first as documented; 1e-15 for the rounding.
    assert!((r.detached_fraction - 0.45).abs() < 1e-15);
    assert_eq!(r.fractions, vec![0.55, 0.40, 0.03, 0.02]);
    // Units cancel: the same grain in m^3 (0.5 mm grain, ~5e-10 m^3).
    let v0 = 5.2e-10;
    let scaled: Vec<f64> = v.iter().map(|f| f * v0).collect();
    let s = classify(&scaled, v0, &PatternRule::default()).unwrap();
    assert_eq!(s.class, r.class);
    assert_eq!(s.n_main, r.n_main);
}

#[test]
fn configurable_rule_from_toml() {
    // Only f_main given: the others take their defaults.
    let rule: PatternRule = toml::from_str("f_main = 0.3").unwrap();
    assert_eq!(rule.f_main, 0.3);
    assert_eq!(rule.f_chip, PatternRule::default().f_chip);
    assert_eq!(
        classify(&[0.55, 0.25, 0.2], 1.0, &rule).unwrap().class,
        NoMainFragment
    );
    assert_eq!(
        classify(&[0.55, 0.25, 0.2], 1.0, &PatternRule::default())
            .unwrap()
            .class,
        ThreeOrMoreMainFragments
    );
    assert!(toml::from_str::<PatternRule>("f_mian = 0.3").is_err());
    // Round trip through JSON, and snake_case class names.
    let json = serde_json::to_string(&rule).unwrap();
    assert_eq!(serde_json::from_str::<PatternRule>(&json).unwrap(), rule);
    assert_eq!(
        serde_json::to_string(&ThreeOrMoreMainFragments).unwrap(),
        "\"three_or_more_main_fragments\""
    );
}

#[test]
fn invalid_rules_and_inputs_are_errors() {
    let d = PatternRule::default();
    for bad in [
        PatternRule { f_main: 0.0, ..d },
        PatternRule { f_main: 0.6, ..d },
        PatternRule {
            f_main: f64::NAN,
            ..d
        },
        PatternRule { f_chip: 0.1, ..d },
        PatternRule { f_chip: 1.1, ..d },
        PatternRule {
            f_debris: -1e-3,
            ..d
        },
        PatternRule { f_debris: 0.2, ..d },
    ] {
        let e = classify(&[1.0], 1.0, &bad).unwrap_err();
        assert!(e.to_string().contains('`'), "names the field: {e}");
    }
    assert!(PatternRule {
        f_chip: 1.0,
        f_debris: 0.0,
        ..d
    }
    .validate()
    .is_ok());
    assert!(classify(&[], 1.0, &d).is_err());
    assert!(classify(&[0.5, -0.1], 1.0, &d).is_err());
    assert!(classify(&[0.5, f64::NAN], 1.0, &d).is_err());
    assert!(classify(&[0.5], 0.0, &d).is_err());
    let e = classify(&[0.5, 0.0], 1.0, &d).unwrap_err();
    assert!(e.to_string().contains("volume[1]"), "{e}");
}
