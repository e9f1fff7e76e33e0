//! Tests of `config.rs`.

use super::*;

#[test]
fn ini_overrides_map_to_params_and_unknown_keys_warn() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x_com1DFACfg.ini");
    std::fs::write(
        &p,
        "[GENERAL]\n# comment\nsimTypeList = null|ent\ndam = False\nmuvoellmy = 0.3\nsphKernelRadius = meshCellSize\nfrictModel = coulomb\nfooBar = 3\n\n[INPUT]\nreleaseScenario = relKot.shp\n",
    )
    .unwrap();
    let c = ConfigBuilder::new().ini_file(&p).unwrap().build().unwrap();
    assert_eq!(c.sim_types, vec!["null", "ent"]);
    assert_eq!(c.release_scenarios, vec!["relKot"]);
    assert_eq!(c.params.mu_voellmy, 0.3);
    assert_eq!(c.params.frict_model, lawine_dfa::params::FrictionModel::Coulomb);
    assert!(c.warnings.iter().any(|w| w.contains("fooBar")));
    assert!(!c.params.dam);
}

#[test]
fn optional_thickness_keys_reach_the_params() {
    // keys unset by default (Option) must not be dropped when an .ini or --set gives them
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("th_com1DFACfg.ini");
    std::fs::write(
        &p,
        "[GENERAL]\nentThFromFile = False\nentTh = 0.8\nsecondaryRelThFromFile = False\nsecondaryRelTh = 0.6\nrelThFromFile = False\nrelTh = 1.5\n",
    )
    .unwrap();
    let c = ConfigBuilder::new().ini_file(&p).unwrap().build().unwrap();
    assert!(!c.params.ent_th_from_file && !c.params.secondary_rel_th_from_file);
    assert_eq!(
        (c.params.ent_th, c.params.secondary_rel_th, c.params.rel_th),
        (Some(0.8), Some(0.6), Some(1.5))
    );
    assert!(c.warnings.is_empty(), "{:?}", c.warnings);
    let c = ConfigBuilder::new().set("ent_th=0.4").unwrap().build().unwrap();
    assert_eq!(c.params.ent_th, Some(0.4));
}

#[test]
fn bad_values_are_errors_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.ini");
    std::fs::write(&p, "[GENERAL]\nmuvoellmy = abc\n").unwrap();
    let e = ConfigBuilder::new().ini_file(&p).unwrap_err().to_string();
    assert!(e.contains("muvoellmy") && e.contains("abc"), "{e}");
    let e = ConfigBuilder::new().set("dt=-1").unwrap().build().unwrap_err().to_string();
    assert!(e.contains("dt"), "{e}");
    let e = ConfigBuilder::new().set("no_such_key=1").unwrap_err().to_string();
    assert!(e.contains("no_such_key"), "{e}");
    let e = ConfigBuilder::new().set("rho=heavy").unwrap_err().to_string();
    assert!(e.contains("rho"), "{e}");
}

#[test]
fn reprojection_methods_map_and_one_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r_com1DFACfg.ini");
    std::fs::write(&p, "[GENERAL]\nreprojMethodForce = 0\nreprojMethodPosition = 2\n").unwrap();
    let c = ConfigBuilder::new().ini_file(&p).unwrap().build().unwrap();
    assert_eq!((c.params.reproj_method_force, c.params.reproj_method_position), (0, 2));
    assert!(c.warnings.is_empty(), "{:?}", c.warnings);
    let d = ConfigBuilder::new().build().unwrap();
    assert_eq!(
        (d.params.reproj_method_force, d.params.reproj_method_position),
        (2, 2),
        "com1DFA's defaults"
    );
    std::fs::write(&p, "[GENERAL]\nreprojMethodPosition = 1\n").unwrap();
    let e = ConfigBuilder::new().ini_file(&p).unwrap().build().unwrap_err().to_string();
    assert!(
        e.contains("reproj_method_position") && e.contains("reprojMethodPosition = 1") && e.contains("not supported"),
        "{e}"
    );
    let e = ConfigBuilder::new()
        .set("reproj_method_force=3")
        .unwrap()
        .build()
        .unwrap_err()
        .to_string();
    assert!(e.contains("reproj_method_force") && e.contains("vertical"), "{e}");
}

#[test]
fn set_and_toml_merge_nested_keys() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("lawine.toml");
    std::fs::write(&p, "stop_crit = 0.02\n[samosat_small]\nmu = 0.25\n").unwrap();
    let c = ConfigBuilder::new()
        .toml_file(&p)
        .unwrap()
        .set("samosat.b=4.5")
        .unwrap()
        .set("frict_model=Voellmy")
        .unwrap()
        .build()
        .unwrap();
    assert_eq!(c.params.stop_crit, 0.02);
    assert_eq!(c.params.samosat_small.mu, 0.25);
    assert_eq!(c.params.samosat.b, 4.5);
    assert_eq!(c.params.frict_model, lawine_dfa::params::FrictionModel::Voellmy);
    let d = ConfigBuilder::new().build().unwrap();
    assert_eq!(d.params, Params::default());
}

#[test]
fn variation_keys_and_value_lists_become_members() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("v_com1DFACfg.ini");
    std::fs::write(
        &p,
        "[GENERAL]\nrelThPercentVariation = 50$3\nmusamosatsmall = 0.2|0.3\nrelThRangeVariation =\n",
    )
    .unwrap();
    let c = ConfigBuilder::new().ini_file(&p).unwrap().build().unwrap();
    assert!(c.warnings.is_empty(), "{:?}", c.warnings);
    assert_eq!(c.variations.len(), 2);
    let m = c.members().unwrap();
    assert_eq!(m.len(), 6);
    assert_eq!(m[1].th, vec![(ThName::Rel, ThStep::Percent { factor: 0.5 })]);
    assert_eq!(m[1].cfg.params.samosat_small.mu, 0.3);
    assert!(m[1].cfg.variations.is_empty() && m[1].cfg.table.contains_key("variation"));
    // lawine.toml: snake_case keys and arrays; --set too
    let t = dir.path().join("lawine.toml");
    std::fs::write(&t, "ent_th_range_variation = \"+0.2$2\"\n[samosat]\nmu = [0.1, 0.2, 0.3]\n").unwrap();
    let c = ConfigBuilder::new()
        .toml_file(&t)
        .unwrap()
        .set("dt=[0.05, 0.1]")
        .unwrap()
        .build()
        .unwrap();
    assert_eq!(c.members().unwrap().len(), 12);
    // a bad value names the key and the file; a varied thickness <= 0 the key
    std::fs::write(&p, "[GENERAL]\nrelThPercentVariation = 50\n").unwrap();
    let e = ConfigBuilder::new().ini_file(&p).unwrap_err().to_string();
    assert!(e.contains("relThPercentVariation") && e.contains("v_com1DFACfg.ini"), "{e}");
    let c = ConfigBuilder::new()
        .set("rel_th_from_file=false")
        .unwrap()
        .set("rel_th=[1.0, -0.5]")
        .unwrap()
        .build()
        .unwrap();
    let e = c.members().unwrap_err().to_string();
    assert!(e.contains("rel_th") && e.contains("not positive"), "{e}");
    // [probana] in lawine.toml is for `lawine ensemble`: no warning
    std::fs::write(&t, "[probana]\nn_sample = 4\n").unwrap();
    assert!(ConfigBuilder::new().toml_file(&t).unwrap().build().unwrap().warnings.is_empty());
}

#[test]
fn every_key_is_documented() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/configuration.md")).unwrap();
    for k in default_table().keys() {
        assert!(doc.contains(&format!("`{k}`")), "docs/configuration.md lacks `{k}`");
    }
}

#[test]
fn the_cloud_keys_come_from_set_toml_and_the_psa_ini_section() {
    // off by default: no psa key in the table (the simulation names stay as they were)
    let c = ConfigBuilder::new().build().unwrap();
    assert!(!c.psa.psa);
    assert!(c.table.keys().all(|k| !is_psa_key(k)));
    let c = ConfigBuilder::new()
        .set("psa=true")
        .unwrap()
        .set("psa_cell_size=20")
        .unwrap()
        .build()
        .unwrap();
    assert!(c.psa.psa);
    assert_eq!(c.psa.psa_cell_size, 20.0);
    assert_eq!(c.table.get("psa_cell_size"), Some(&Value::Float(20.0)));
    let d = tempfile::tempdir().unwrap();
    let ini = d.path().join("x_com1DFACfg.ini");
    std::fs::write(&ini, "[GENERAL]\nmu = 0.2\n[PSA]\npsa = True\npsa_settling_velocity = 0.15\n").unwrap();
    let c = ConfigBuilder::new().ini_file(&ini).unwrap().build().unwrap();
    assert!(c.psa.psa);
    assert_eq!(c.psa.psa_settling_velocity, 0.15);
    let toml = d.path().join("lawine.toml");
    std::fs::write(&toml, "psa = true\npsa_rho_inj = 5.0\n").unwrap();
    let c = ConfigBuilder::new().toml_file(&toml).unwrap().build().unwrap();
    assert_eq!(c.psa.psa_rho_inj, 5.0);
}

#[test]
fn a_cloud_key_out_of_range_names_the_key_and_the_range() {
    for (kv, key) in [
        ("psa_settling_velocity=-0.1", "psa_settling_velocity"),
        ("psa_cfl=1.5", "psa_cfl"),
        ("psa_rho_air=0", "psa_rho_air"),
    ] {
        let e = ConfigBuilder::new().set("psa=true").unwrap().set(kv).unwrap().build().unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(key) && msg.contains("must be"), "{msg}");
    }
    let e = ConfigBuilder::new().set("psa_nonsense=1").unwrap_err();
    assert!(e.to_string().contains("psa_nonsense"));
    let d = tempfile::tempdir().unwrap();
    let ini = d.path().join("x.ini");
    std::fs::write(&ini, "[PSA]\npsa_cfl = fast\n").unwrap();
    let e = ConfigBuilder::new().ini_file(&ini).unwrap_err();
    assert!(e.to_string().contains("psa_cfl"), "{e}");
}
