//! The com1DFA `.ini` keys lawine reads (`ConfigBuilder::ini_file` in `config.rs`): each
//! com1DFA name with the lawine key it sets and the conversion of its value, or why it is
//! ignored. Also the value parsers the configuration shares (booleans, `|`-separated lists).
//! Depends on nothing of the configuration: `config.rs` uses it, never the reverse.

use toml::Value;

/// `a|b|c` or `a,b,c` as trimmed, non-empty items.
pub(crate) fn split_list(s: &str) -> Vec<String> {
    s.split(['|', ','])
        .map(|x| x.trim().to_string())
        .filter(|x| !x.is_empty())
        .collect()
}

/// A com1DFA boolean: True/False, yes/no, on/off, 1/0 (any case).
pub(crate) fn parse_bool(s: &str) -> Result<bool, String> {
    match s.trim().to_ascii_lowercase().as_str() {
        "true" | "yes" | "on" | "1" => Ok(true),
        "false" | "no" | "off" | "0" => Ok(false),
        o => Err(format!("`{o}` is not a boolean (True/False)")),
    }
}

/// How a value of the `.ini` becomes a TOML value (or an error message).
pub(crate) type Conv = fn(&str) -> Result<Value, String>;

/// What lawine does with a com1DFA key.
pub(crate) enum IniKey {
    /// sets this lawine key with this conversion
    Map(&'static str, Conv),
    /// not used by lawine, and why
    Ignored(&'static str),
    /// not a com1DFA key lawine knows
    Unknown,
}

pub(crate) fn f(v: &str) -> Result<Value, String> {
    v.parse::<f64>().map(Value::Float).map_err(|_| format!("`{v}` is not a number"))
}
fn i(v: &str) -> Result<Value, String> {
    v.parse::<i64>().map(Value::Integer).map_err(|_| format!("`{v}` is not an integer"))
}
fn b(v: &str) -> Result<Value, String> {
    parse_bool(v).map(Value::Boolean)
}
fn list(v: &str) -> Result<Value, String> {
    Ok(Value::Array(split_list(v).into_iter().map(Value::String).collect()))
}
fn kernel(v: &str) -> Result<Value, String> {
    if v.eq_ignore_ascii_case("meshCellSize") {
        Ok(Value::Float(0.0))
    } else {
        f(v)
    }
}
fn frict(v: &str) -> Result<Value, String> {
    lawine_dfa::params::FrictionModel::parse(v)
        .map(|m| Value::String(m.name().into()))
        .ok_or_else(|| format!("`{v}` is not a supported friction model (samosAT, samosATSmall, samosATMedium, samosATAuto, Coulomb, Voellmy, VoellmyMinShear, CoulombMinShear, spatialVoellmy)"))
}
fn mppm(v: &str) -> Result<Value, String> {
    lawine_dfa::params::MassPerParticleMethod::parse(v)
        .map(|_| Value::String(v.to_ascii_uppercase()))
        .ok_or_else(|| format!("`{v}`: use MPPDH, MPPDIR or MPPKR"))
}
fn dist(v: &str) -> Result<Value, String> {
    lawine_dfa::params::PartDistribution::parse(v)
        .map(|_| Value::String(v.to_ascii_lowercase()))
        .ok_or_else(|| format!("`{v}`: use random, uniform or semirandom"))
}
fn stopty(v: &str) -> Result<Value, String> {
    match lawine_dfa::params::StopCritType::parse(v) {
        Some(lawine_dfa::params::StopCritType::KinEnergy) => Ok(Value::String("kinEnergy".into())),
        Some(lawine_dfa::params::StopCritType::MassFlowing) => Ok(Value::String("massFlowing".into())),
        None => Err(format!("`{v}`: use kinEnergy or massFlowing")),
    }
}

/// The lawine key (and conversion) of the com1DFA key `k`.
pub(crate) fn ini_key(k: &str) -> IniKey {
    use IniKey::*;
    match k {
        "simTypeList" => Map("sim_type_list", list),
        "releaseScenario" => Map("release_scenario", list),
        "rho" => Map("rho", f),
        "rhoEnt" => Map("rho_ent", f),
        "gravAcc" => Map("grav_acc", f),
        "dt" => Map("dt", f),
        "tEnd" => Map("t_end", f),
        "sphKernelRadiusTimeStepping" => Map("cfl_time_stepping", b),
        "cMax" => Map("c_max", f),
        "stopCritType" => Map("stop_crit_type", stopty),
        "uFlowingThreshold" => Map("u_flowing_threshold", f),
        "stopCrit" => Map("stop_crit", f),
        "meshCellSize" => Map("mesh_cell_size", f),
        "meshCellSizeThreshold" => Map("mesh_cell_size_threshold", f),
        "massPerParticleDeterminationMethod" => Map("mass_per_particle_method", mppm),
        "massPerPart" => Map("mass_per_part", f),
        "deltaTh" => Map("delta_th", f),
        "nPPK0" => Map("n_ppk0", f),
        "sphKR0" => Map("sph_kr0", f),
        "aPPK" => Map("a_ppk", f),
        "initPartDistType" => Map("init_part_dist_type", dist),
        "seed" => Map("seed", i),
        "thresholdMassSplit" => Map("threshold_mass_split", f),
        "thresholdPointInPoly" => Map("threshold_point_in_poly", f),
        "sphOption" => Map("sph_option", i),
        "sphKernelRadius" => Map("sph_kernel_radius", kernel),
        "minRKern" => Map("min_r_kern", f),
        "viscOption" => Map("visc_option", i),
        "subgridMixingFactor" => Map("subgrid_mixing_factor", f),
        "curvAccInFriction" => Map("curv_acc_in_friction", i),
        "curvAccInTangent" => Map("curv_acc_in_tangent", i),
        "curvAccInGradient" => Map("curv_acc_in_gradient", i),
        "explicitFriction" => Map("explicit_friction", i),
        "centeredPosition" => Map("centered_position", i),
        "reprojectionIterations" => Map("reprojection_iterations", i),
        "reprojMethodForce" => Map("reproj_method_force", i),
        "reprojMethodPosition" => Map("reproj_method_position", i),
        "velMagMin" => Map("vel_mag_min", f),
        "depMin" => Map("dep_min", f),
        "frictModel" => Map("frict_model", frict),
        "volClassSmall" => Map("vol_class_small", f),
        "volClassMedium" => Map("vol_class_medium", f),
        "musamosat" => Map("samosat.mu", f),
        "tau0samosat" => Map("samosat.tau0", f),
        "Rs0samosat" => Map("samosat.rs0", f),
        "kappasamosat" => Map("samosat.kappa", f),
        "Rsamosat" => Map("samosat.r", f),
        "Bsamosat" => Map("samosat.b", f),
        "musamosatsmall" => Map("samosat_small.mu", f),
        "tau0samosatsmall" => Map("samosat_small.tau0", f),
        "Rs0samosatsmall" => Map("samosat_small.rs0", f),
        "kappasamosatsmall" => Map("samosat_small.kappa", f),
        "Rsamosatsmall" => Map("samosat_small.r", f),
        "Bsamosatsmall" => Map("samosat_small.b", f),
        "musamosatmedium" => Map("samosat_medium.mu", f),
        "tau0samosatmedium" => Map("samosat_medium.tau0", f),
        "Rs0samosatmedium" => Map("samosat_medium.rs0", f),
        "kappasamosatmedium" => Map("samosat_medium.kappa", f),
        "Rsamosatmedium" => Map("samosat_medium.r", f),
        "Bsamosatmedium" => Map("samosat_medium.b", f),
        "muvoellmy" => Map("mu_voellmy", f),
        "xsivoellmy" => Map("xsi_voellmy", f),
        "muvoellmyminshear" => Map("mu_voellmy_min_shear", f),
        "xsivoellmyminshear" => Map("xsi_voellmy_min_shear", f),
        "tau0voellmyminshear" => Map("tau0_voellmy_min_shear", f),
        "mucoulomb" => Map("mu_coulomb", f),
        "mucoulombminshear" => Map("mu_coulomb_min_shear", f),
        "tau0coulombminshear" => Map("tau0_coulomb_min_shear", f),
        "relTh" => Map("rel_th", f),
        "entEroEnergy" => Map("ent_ero_energy", f),
        "entShearResistance" => Map("ent_shear_resistance", f),
        "entDefResistance" => Map("ent_def_resistance", f),
        "entThIfMissingInShp" => Map("ent_th_if_missing", f),
        "entThFromFile" => Map("ent_th_from_file", b),
        "entTh" => Map("ent_th", f),
        "distSplitPart" => Map("dist_split_part", f),
        "splitOption" => Map("split_option", i),
        "nSplit" => Map("n_split", i),
        "cMinNPPK" => Map("c_min_nppk", f),
        "cMaxNPPK" => Map("c_max_nppk", f),
        "cMinMass" => Map("c_min_mass", f),
        "cMaxnMass" => Map("c_max_n_mass", f),
        "cResH" => Map("c_res_h", f),
        "detrainment" => Map("detrainment", b),
        "detK" => Map("det_k", f),
        "forestVMin" => Map("forest_v_min", f),
        "forestThMin" => Map("forest_th_min", f),
        "forestVMax" => Map("forest_v_max", f),
        "forestThMax" => Map("forest_th_max", f),
        "relThFromFile" => Map("rel_th_from_file", b),
        "initialiseParticlesFromFile" | "particleFile" => Ignored("particles are always initialised from the release areas"),
        "dam" => Map("dam", b),
        "restitutionCoefficient" => Map("restitution_coefficient", f),
        "dissDam" => Map("diss_dam", b),
        "nIterDam" => Ignored("a particle meets a dam once per time step (com1DFA's default nIterDam = 1)"),
        "secRelArea" => Map("sec_rel_area", b),
        "secondaryRelTh" => Map("secondary_rel_th", f),
        "secondaryRelThFromFile" => Map("secondary_rel_th_from_file", b),
        "modelType" | "resType" | "tSteps" => Ignored("lawine writes ppr, pft and pfv peak files"),
        _ => Unknown,
    }
}
