//! The example plugin's laws, loaded through the host, against their closed forms.

mod common;

use fdem_core::laws::{CohesiveLaw, CohesiveResponse, InitiationCriterion, Registry};
use std::sync::Arc;

fn reg() -> Arc<Registry> {
    Arc::new(common::registry().0)
}

/// Drive one point along `dir * s` for the sampled `path`, integrating the work by the
/// trapezoidal rule; returns (work - recoverable at the end, largest effective traction,
/// last response).
fn drive(law: &dyn CohesiveLaw, dir: [f64; 3], path: &[f64]) -> (f64, f64, CohesiveResponse) {
    let mut state = vec![0.0; law.n_state()];
    law.init_state(0, &mut state);
    let (mut work, mut peak) = (0.0, 0.0f64);
    let (mut pt, mut pd) = ([0.0; 3], [0.0; 3]);
    let mut last = CohesiveResponse::default();
    for &s in path {
        let d = [dir[0] * s, dir[1] * s, dir[2] * s];
        let r = law.update(&d, &mut state);
        for k in 0..3 {
            work += 0.5 * (r.traction[k] + pt[k]) * (d[k] - pd[k]);
        }
        peak = peak.max(
            (r.traction[0].max(0.0).powi(2) + r.traction[1].powi(2) + r.traction[2].powi(2)).sqrt(),
        );
        pt = r.traction;
        pd = d;
        last = r;
    }
    (work - last.recoverable, peak, last)
}

/// `n` equal steps from `a` to `b` (excluding `a`), plus `extra` samples, sorted.
fn path(a: f64, b: f64, n: usize, extra: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = (1..=n).map(|i| a + (b - a) * i as f64 / n as f64).collect();
    v.extend_from_slice(extra);
    v.sort_by(|x, y| x.partial_cmp(y).unwrap());
    v
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Dissipation of exponential softening, G(delta) = sigma d0/2 + sigma dc (1 - e^-x) -
/// sigma e^-x delta/2 with x = (delta - d0)/dc (module docs of `exp_softening`), in mode I
/// and in a mixed direction (the law is isotropic in the effective separation).
/// Tolerance: the onset kink is a sample point, so the trapezoidal error is bounded by
/// L h^2 max|t''| / 12 with h = L / n: for L = 30 dc and n = 30,000 that is 2.5e-6 sigma dc,
/// below 3e-6 G_C; we assert 1e-5 relative.
#[test]
fn exp_softening_dissipates_its_closed_form() {
    let (k, sigma, g_c) = (9.44e13, 25.3e6, 100.0);
    let law =
        common::build::<dyn CohesiveLaw>(&reg(), "{ type = \"example/exp_softening\" }").unwrap();
    assert_eq!(law.max_stiffness(), [k; 3]);
    let d0 = sigma / k;
    let dc = g_c / sigma - d0 / 2.0;
    let g = |delta: f64| {
        let e = (-(delta - d0) / dc).exp();
        sigma * d0 / 2.0 + sigma * dc * (1.0 - e) - sigma * e * delta / 2.0
    };
    for dir in [[1.0, 0.0, 0.0], [0.6, 0.8, 0.0]] {
        // Partial: to d0 + 2 dc, then unloading to half (secant, dissipates nothing more).
        let end = d0 + 2.0 * dc;
        let mut p = path(0.0, end, 20_000, &[d0]);
        p.extend((1..=100).map(|i| end * (1.0 - 0.5 * i as f64 / 100.0)));
        let (diss, peak, _) = drive(law.as_ref(), dir, &p);
        assert!(rel(diss, g(end)) < 1e-5, "{dir:?}: {diss} vs {}", g(end));
        // Onset is sampled: the peak effective traction is sigma_max (round-off only).
        assert!(rel(peak, sigma) < 1e-12, "{peak}");
        // Total: to d0 + 30 dc, where e^-30 leaves 1e-13 G_C undissipated.
        let (diss, _, last) = drive(law.as_ref(), dir, &path(0.0, d0 + 30.0 * dc, 30_000, &[d0]));
        assert!(rel(diss, g_c) < 1e-5, "{dir:?}: {diss}");
        // Mode mix: shear share of the proportional path (0 and 0.8^2), round-off only.
        let chi = dir[1] * dir[1];
        assert!((last.mode_mix - chi).abs() < 1e-12, "{}", last.mode_mix);
    }
}

/// Compression: the normal penalty stays undamaged after full softening.
#[test]
fn exp_softening_closed_crack_does_not_interpenetrate() {
    let k = 9.44e13;
    let law =
        common::build::<dyn CohesiveLaw>(&reg(), "{ type = \"example/exp_softening\" }").unwrap();
    let mut s = vec![0.0; law.n_state()];
    law.init_state(0, &mut s);
    law.update(&[1e-4, 0.0, 0.0], &mut s); // ~26 dc past onset: D = 1 - 5e-14
    let r = law.update(&[-1e-7, 2e-7, 0.0], &mut s);
    assert_eq!(
        r.traction[0],
        k * -1e-7,
        "normal compression is undamaged (exact product)"
    );
    assert!(
        r.traction[1].abs() < 1e-9 * k * 2e-7,
        "shear is fully softened: {}",
        r.traction[1]
    );
}

fn weibull(text: &str) -> Box<dyn InitiationCriterion> {
    common::build::<dyn InitiationCriterion>(&reg(), text).unwrap()
}

fn factors(c: &dyn InitiationCriterion, points: impl Iterator<Item = usize>, n: usize) -> Vec<f64> {
    let mut w = vec![0.0; n];
    for p in points {
        c.init_state(p, &mut w[p..p + 1]);
    }
    w
}

/// Strength factors follow Weibull(m): the Kolmogorov-Smirnov distance of 20,000 CIEs
/// to F(x) = 1 - exp(-x^m) stays below the 0.1 % critical value 1.95 / sqrt(N) = 0.0138
/// (the seed is fixed, so this is deterministic; a wrong exponent or a biased generator
/// gives distances of order 0.1). Points of one CIE share their factor.
#[test]
fn weibull_factors_follow_the_distribution() {
    let m = 6.0;
    let c = weibull("{ type = \"example/weibull_strength\", modulus = 6.0, seed = 42 }");
    assert_eq!(c.n_state(), 1);
    let n_cie = 20_000;
    let w = factors(c.as_ref(), 0..3 * n_cie, 3 * n_cie);
    for e in 0..n_cie {
        assert_eq!(w[3 * e].to_bits(), w[3 * e + 1].to_bits());
        assert_eq!(w[3 * e].to_bits(), w[3 * e + 2].to_bits());
    }
    let mut x: Vec<f64> = (0..n_cie).map(|e| w[3 * e]).collect();
    x.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let nf = n_cie as f64;
    let ks = x
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let f = 1.0 - (-v.powf(m)).exp();
            (f - i as f64 / nf).max((i + 1) as f64 / nf - f)
        })
        .fold(0.0, f64::max);
    assert!(ks < 1.95 / nf.sqrt(), "KS distance {ks}");
}

/// The field depends on (seed, CIE) only: initialising in reverse order gives the same
/// bits; another seed gives another field.
#[test]
fn weibull_factors_do_not_depend_on_order() {
    let n = 3000;
    let c = weibull("{ type = \"example/weibull_strength\", seed = 3 }");
    let fwd = factors(c.as_ref(), 0..n, n);
    let rev = factors(c.as_ref(), (0..n).rev(), n);
    assert!(fwd
        .iter()
        .zip(&rev)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    let other = factors(
        weibull("{ type = \"example/weibull_strength\", seed = 4 }").as_ref(),
        0..n,
        n,
    );
    let same = fwd.iter().zip(&other).filter(|(a, b)| a == b).count();
    assert_eq!(same, 0, "independent fields share no factor");
}

/// Index and onset fraction with the point's strengths w N_max, w S_max (exact: scaling
/// by 0.5 and 2 and dividing by the same product are exact in binary floating point).
#[test]
fn weibull_index_uses_the_point_strength() {
    let c = weibull("{ type = \"example/weibull_strength\", n_max = 20e6, s_max = 10e6 }");
    let mut s = [0.0];
    c.init_state(7, &mut s);
    let w = s[0];
    assert!(w > 0.0 && w.is_finite());
    let tn = 0.5 * (w * 20e6);
    assert_eq!(c.index(&[tn, 0.0, 0.0], &s), 0.5);
    let o = c.check(&[0.0, 2.0 * (w * 10e6), 0.0], &[0.0, 1e-6, 0.0], &s);
    assert_eq!((o.index, o.fraction, o.shear_ratio), (2.0, 0.5, 1.0));
    assert_eq!(
        c.index(&[-1e12, 0.0, 0.0], &s),
        0.0,
        "compression never initiates"
    );
}

/// A plugin criterion inside the built-in bilinear law (a nested table resolved through
/// the registry): onset at w N_max / k_n and d_sep = 2 G_nC / (w N_max) in mode I
/// (closed forms; round-off only, 1e-12).
#[test]
fn plugin_criterion_inside_builtin_law() {
    let law = common::build::<dyn CohesiveLaw>(
        &reg(),
        "{ type = \"bilinear\", initiation = { type = \"example/weibull_strength\", modulus = 5.0, seed = 7 } }",
    )
    .unwrap();
    let own = fdem_plugins::bilinear::slot::COUNT;
    assert_eq!(law.n_state(), own + 1);
    let mut s = vec![0.0; law.n_state()];
    law.init_state(4, &mut s);
    let w = s[own];
    let (k_n, n_max, g_nc) = (fdem_plugins::bilinear::QUARTZ_KN, 25.3e6, 100.0);
    let d0 = w * n_max / k_n;
    law.update(&[0.5 * d0, 0.0, 0.0], &mut s);
    assert_eq!(s[0], 0.0, "not initiated below w N_max");
    law.update(&[1.5 * d0, 0.0, 0.0], &mut s);
    use fdem_plugins::bilinear::slot;
    assert!(rel(s[slot::DELTA_0], d0) < 1e-12);
    assert!(rel(s[slot::DELTA_SEP], 2.0 * g_nc / (w * n_max)) < 1e-12);
}

/// Serialization writes `type = "namespace/name"` and the resolved parameters (defaults
/// filled in by the plugin); the text builds the same law again. The plugin bilinear law
/// records exactly the table the built-in records.
#[test]
fn serialization_round_trip() {
    let reg = reg();
    let law =
        common::build::<dyn CohesiveLaw>(&reg, "{ type = \"example/exp_softening\", k = 5e13 }")
            .unwrap();
    let text = toml::to_string(&law).unwrap();
    let v: toml::Table = toml::from_str(&text).unwrap();
    assert_eq!(v["type"].as_str(), Some("example/exp_softening"));
    assert_eq!(v["k"].as_float(), Some(5e13));
    assert_eq!(v["sigma_max"].as_float(), Some(25.3e6), "default filled in");
    let again = reg
        .with_current(|| reg.build::<dyn CohesiveLaw>(toml::Value::Table(v)))
        .unwrap();
    let (mut s1, mut s2) = (vec![0.0; 2], vec![0.0; 2]);
    law.init_state(0, &mut s1);
    again.init_state(0, &mut s2);
    for d in [[1e-7, 0.0, 0.0], [2e-6, 1e-6, 0.0], [1e-6, 0.0, 0.0]] {
        assert_eq!(law.update(&d, &mut s1), again.update(&d, &mut s2));
    }

    let as_table = |l: &dyn CohesiveLaw| {
        let mut t: toml::Table = toml::from_str(&toml::to_string(l).unwrap()).unwrap();
        t.remove("type");
        t
    };
    let b = common::build::<dyn CohesiveLaw>(&reg, "{ type = \"bilinear\" }").unwrap();
    let p = common::build::<dyn CohesiveLaw>(&reg, "{ type = \"example/bilinear\" }").unwrap();
    assert_eq!(as_table(b.as_ref()), as_table(p.as_ref()));
}

/// Two host threads evaluating disjoint halves of one batch at once give the bits of one
/// single-threaded call (per-thread scratch, no shared mutable state in the law).
#[test]
fn concurrent_batches_match_serial() {
    let law =
        common::build::<dyn CohesiveLaw>(&reg(), "{ type = \"example/exp_softening\" }").unwrap();
    let n = 2000;
    let delta: Vec<[f64; 3]> = (0..n)
        .map(|i| {
            [
                1e-8 * i as f64,
                3e-9 * (i % 17) as f64,
                -2e-9 * (i % 5) as f64,
            ]
        })
        .collect();
    let ns = law.n_state();
    let mut init = vec![0.0; n * ns];
    for i in 0..n {
        law.init_state(i, &mut init[i * ns..(i + 1) * ns]);
    }
    let (mut s1, mut o1) = (init.clone(), vec![CohesiveResponse::default(); n]);
    law.update_batch(&delta, &mut s1, &mut o1);
    let (mut s2, mut o2) = (init, vec![CohesiveResponse::default(); n]);
    let h = n / 2;
    let (sa, sb) = s2.split_at_mut(h * ns);
    let (oa, ob) = o2.split_at_mut(h);
    let law = law.as_ref();
    std::thread::scope(|sc| {
        sc.spawn(|| law.update_batch(&delta[..h], sa, oa));
        sc.spawn(|| law.update_batch(&delta[h..], sb, ob));
    });
    assert_eq!(o1, o2);
    assert_eq!(s1, s2);
}

/// What `fdem plugins` shows: the namespace, every law with its kind, and parameter
/// defaults taken from the plugin's `Default`; the plugin bilinear law documents the same
/// defaults as the built-in (an independent listing of the same parameters).
#[test]
fn plugin_listing() {
    use fdem_core::laws::dynamic::plugin_report;
    use fdem_core::laws::LawKind;
    let (reg, info) = common::registry();
    assert_eq!(info.namespace, "example");
    assert_eq!(info.sdk_version, fdem_plugin_sdk::SDK_VERSION);
    let mut names: Vec<(&str, LawKind)> = info
        .laws
        .iter()
        .map(|l| (l.name.as_str(), l.kind))
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            ("example/bad_intact", LawKind::Cohesive),
            ("example/bilinear", LawKind::Cohesive),
            ("example/exp_softening", LawKind::Cohesive),
            ("example/fails_mid_run", LawKind::Cohesive),
            ("example/linear_elastic", LawKind::Solid),
            ("example/panics", LawKind::Cohesive),
            ("example/weibull_strength", LawKind::Initiation),
        ]
    );
    let report = plugin_report(&info);
    assert!(
        report.contains("cohesive law `example/exp_softening`: exponential softening"),
        "{report}"
    );
    assert!(
        report.contains("      g_c [J/m^2] = 100.0: fracture energy"),
        "{report}"
    );
    let find = |name: &str| {
        reg.all_infos()
            .into_iter()
            .find(|i| i.name == name)
            .unwrap_or_else(|| panic!("{name} registered"))
            .clone()
    };
    let (b, p) = (find("bilinear"), find("example/bilinear"));
    assert_eq!(p.origin, info.path.display().to_string());
    for key in ["k_n", "k_s", "k_t", "g_nc", "g_sc"] {
        let d =
            |i: &fdem_core::laws::LawInfo| i.params.iter().find(|q| q.0 == key).unwrap().2.clone();
        assert_eq!(d(&b), d(&p), "{key}");
    }
}
