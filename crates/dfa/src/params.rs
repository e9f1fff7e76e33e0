//! Every model and numerics parameter of a simulation, with com1DFA's
//! defaults (model.md; com1DFA 2.1 `com1DFACfg.ini`). Field names are the
//! snake_case TOML keys of `lawine.toml`; the com1DFA name is in each doc.

use serde::{Deserialize, Serialize};

/// Friction law (model.md §4.4). com1DFA `frictModel`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FrictionModel {
    /// samosAT, standard calibration
    #[serde(rename = "samosAT")]
    SamosAT,
    /// samosAT, calibration for small avalanches
    #[serde(rename = "samosATSmall")]
    SamosATSmall,
    /// samosAT, calibration for medium avalanches
    #[serde(rename = "samosATMedium")]
    SamosATMedium,
    /// small if release volume < `vol_class_small`, medium if < `vol_class_medium`, else standard
    #[serde(rename = "samosATAuto")]
    SamosATAuto,
    /// Coulomb: `tau = mu sigma_b`
    Coulomb,
    /// Voellmy: `tau = mu sigma_b + rho g |u|^2 / xi`
    Voellmy,
    /// Voellmy plus the minimum shear stress `tau0`
    VoellmyMinShear,
    /// Coulomb plus the minimum shear stress `tau0`
    CoulombMinShear,
    /// Voellmy with mu and xi per cell (rasters)
    #[serde(rename = "spatialVoellmy")]
    SpatialVoellmy,
}

impl FrictionModel {
    /// The model of a com1DFA `frictModel` name (case-insensitive).
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s.to_ascii_lowercase().as_str() {
            "samosat" => Self::SamosAT,
            "samosatsmall" => Self::SamosATSmall,
            "samosatmedium" => Self::SamosATMedium,
            "samosatauto" => Self::SamosATAuto,
            "coulomb" => Self::Coulomb,
            "voellmy" => Self::Voellmy,
            "voellmyminshear" => Self::VoellmyMinShear,
            "coulombminshear" => Self::CoulombMinShear,
            "spatialvoellmy" => Self::SpatialVoellmy,
            _ => return None,
        })
    }
    /// The com1DFA name of the model.
    pub fn name(&self) -> &'static str {
        match self {
            Self::SamosAT => "samosAT",
            Self::SamosATSmall => "samosATSmall",
            Self::SamosATMedium => "samosATMedium",
            Self::SamosATAuto => "samosATAuto",
            Self::Coulomb => "Coulomb",
            Self::Voellmy => "Voellmy",
            Self::VoellmyMinShear => "VoellmyMinShear",
            Self::CoulombMinShear => "CoulombMinShear",
            Self::SpatialVoellmy => "spatialVoellmy",
        }
    }
}

/// Lateral pressure force method (model.md §4.7).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PressureMethod {
    /// SPH gradient of the flow thickness (Granig et al. 2015); variant by `sph_option`.
    Sph,
    /// Legacy auxiliary-grid gradient (pre-2015 SamosAT "standard" mode).
    Grid,
    /// No lateral pressure.
    None,
}

impl PressureMethod {
    /// The method of a name (`sph`; `grid`, `legacy` or `standard`; `none` or `off`; case-insensitive).
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s.to_ascii_lowercase().as_str() {
            "sph" => Self::Sph,
            "grid" | "legacy" | "standard" => Self::Grid,
            "none" | "off" => Self::None,
            _ => return None,
        })
    }
}

/// How the mass per particle is chosen (com1DFA `massPerParticleDeterminationMethod`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum MassPerParticleMethod {
    /// massPerPart = rho * csz^2 * deltaTh
    MPPDH,
    /// fixed massPerPart
    MPPDIR,
    /// nPPK particles per kernel disc
    MPPKR,
}

impl MassPerParticleMethod {
    /// The method of a com1DFA name (case-insensitive).
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s.to_ascii_uppercase().as_str() {
            "MPPDH" => Self::MPPDH,
            "MPPDIR" => Self::MPPDIR,
            "MPPKR" => Self::MPPKR,
            _ => return None,
        })
    }
}

/// How particles are placed in a release cell (com1DFA `initPartDistType`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PartDistribution {
    /// uniformly random positions
    Random,
    /// a regular pattern
    Uniform,
    /// a regular pattern with random offsets
    Semirandom,
}

impl PartDistribution {
    /// The distribution of a com1DFA name (case-insensitive).
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s.to_ascii_lowercase().as_str() {
            "random" => Self::Random,
            "uniform" => Self::Uniform,
            "semirandom" => Self::Semirandom,
            _ => return None,
        })
    }
}

/// The measure of motion the stop criterion watches (com1DFA `stopCritType`, model.md §4.11).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum StopCritType {
    /// total kinetic energy
    #[serde(rename = "kinEnergy")]
    KinEnergy,
    /// mass moving faster than `u_flowing_threshold`
    #[serde(rename = "massFlowing")]
    MassFlowing,
}

impl StopCritType {
    /// The measure of a com1DFA name (case-insensitive).
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s.to_ascii_lowercase().as_str() {
            "kinenergy" => Self::KinEnergy,
            "massflowing" => Self::MassFlowing,
            _ => return None,
        })
    }
}

/// One SamosAT calibration set.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SamosCoeffs {
    /// Coulomb friction coefficient [-]
    pub mu: f64,
    /// minimum shear stress \[Pa\]
    pub tau0: f64,
    /// `Rs0` [-]
    pub rs0: f64,
    /// von Kármán constant `kappa` [-]
    pub kappa: f64,
    /// roughness length `R` \[m\]
    pub r: f64,
    /// `B` [-]
    pub b: f64,
}

/// All parameters. Defaults = com1DFA 2.1 defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    // --- material
    /// flow density [kg/m3] (`rho`)
    pub rho: f64,
    /// density of entrained snow [kg/m3] (`rhoEnt`)
    pub rho_ent: f64,
    /// gravity [m/s2] (`gravAcc`)
    pub grav_acc: f64,
    // --- time stepping
    /// fixed time step \[s\] (`dt`)
    pub dt: f64,
    /// end time \[s\] (`tEnd`)
    pub t_end: f64,
    /// com1DFA's kernel-radius time step `dt = c_max * min(csz, r_k)` (`sphKernelRadiusTimeStepping`)
    pub cfl_time_stepping: bool,
    /// factor of com1DFA's kernel-radius time step `dt = c_max * min(csz, r_k)` [s/m] (`cMax`)
    pub c_max: f64,
    /// adaptive CFL step: `dt = min(dt, cfl * r_k / max|u|)`; 0 = off [-] (lawine only)
    pub cfl: f64,
    /// stop criterion type (`stopCritType`)
    pub stop_crit_type: StopCritType,
    /// stop when value < stop_crit x running maximum [-] (`stopCrit`)
    pub stop_crit: f64,
    /// velocity above which mass counts as flowing [m/s] (`uFlowingThreshold`)
    pub u_flowing_threshold: f64,
    // --- mesh
    /// computational cell size \[m\] (`meshCellSize`)
    pub mesh_cell_size: f64,
    /// resample the DEM when its cell size differs by more \[m\] (`meshCellSizeThreshold`)
    pub mesh_cell_size_threshold: f64,
    // --- particles
    /// (`massPerParticleDeterminationMethod`)
    pub mass_per_particle_method: MassPerParticleMethod,
    /// mass per particle for MPPDIR \[kg\] (`massPerPart`)
    pub mass_per_part: f64,
    /// release thickness per particle for MPPDH \[m\] (`deltaTh`)
    pub delta_th: f64,
    /// reference number of particles per kernel disc for MPPKR [-] (`nPPK0`)
    pub n_ppk0: f64,
    /// reference kernel radius for MPPKR \[m\] (`sphKR0`)
    pub sph_kr0: f64,
    /// exponent for MPPKR [-] (`aPPK`)
    pub a_ppk: f64,
    /// initial particle layout (`initPartDistType`)
    pub init_part_dist_type: PartDistribution,
    /// random seed (`seed`)
    pub seed: u64,
    /// split particles heavier than this times massPerPart [-] (`thresholdMassSplit`)
    pub threshold_mass_split: f64,
    /// tolerance for points on polygon boundaries \[m\] (`thresholdPointInPoly`)
    pub threshold_point_in_poly: f64,
    // --- lateral pressure
    /// `sph` | `grid` (legacy) | `none`
    pub pressure_method: PressureMethod,
    /// SPH variant 1 (horizontal, g), 2 (3-D, g_eff), 3 (tangent plane) (`sphOption`; 0 = pressure off)
    pub sph_option: u8,
    /// kernel radius \[m\]; 0 = mesh cell size (`sphKernelRadius`)
    pub sph_kernel_radius: f64,
    /// minimum distance as fraction of the kernel radius [-] (`minRKern`)
    pub min_r_kern: f64,
    // --- viscosity, curvature, friction numerics
    /// artificial viscosity on/off (`viscOption` 1/0)
    pub visc_option: u8,
    /// (`subgridMixingFactor`)
    pub subgrid_mixing_factor: f64,
    /// curvature acceleration in friction 0/1 (`curvAccInFriction`)
    pub curv_acc_in_friction: u8,
    /// curvature acceleration in the tangential gravity 0/1 (`curvAccInTangent`)
    pub curv_acc_in_tangent: u8,
    /// curvature acceleration in the pressure gradient 0/1 (`curvAccInGradient`)
    pub curv_acc_in_gradient: u8,
    /// explicit friction 1, implicit 0 (`explicitFriction`)
    pub explicit_friction: u8,
    /// centred position update 1/0 (`centeredPosition`)
    pub centered_position: u8,
    /// iterations of the surface reprojection (`reprojectionIterations`)
    pub reprojection_iterations: usize,
    /// how the forces put the estimated end point of the step on the surface (model.md §4.2,
    /// `reprojMethodForce`): 2 along the normal, SamosAT style (com1DFA's default), 0
    /// vertically (the point below or above it)
    pub reproj_method_force: u8,
    /// how the position update puts the new position on the surface (model.md §4.8,
    /// `reprojMethodPosition`): 2 along the normal, SamosAT style (com1DFA's default), 0
    /// vertically
    pub reproj_method_position: u8,
    /// minimum velocity magnitude [m/s] (`velMagMin`)
    pub vel_mag_min: f64,
    /// minimum flow thickness in friction \[m\] (`depMin`)
    pub dep_min: f64,
    // --- friction
    /// (`frictModel`)
    pub frict_model: FrictionModel,
    /// samosATAuto: small below this release volume \[m3\] (`volClassSmall`)
    pub vol_class_small: f64,
    /// samosATAuto: medium below this release volume \[m3\] (`volClassMedium`)
    pub vol_class_medium: f64,
    /// standard calibration (`musamosat`, `tau0samosat`, `Rs0samosat`, `kappasamosat`, `Rsamosat`, `Bsamosat`)
    pub samosat: SamosCoeffs,
    /// small-avalanche calibration (`...samosatsmall`)
    pub samosat_small: SamosCoeffs,
    /// medium-avalanche calibration (`...samosatmedium`)
    pub samosat_medium: SamosCoeffs,
    /// (`muvoellmy`) [-]
    pub mu_voellmy: f64,
    /// (`xsivoellmy`) [m/s2]
    pub xsi_voellmy: f64,
    /// (`muvoellmyminshear`)
    pub mu_voellmy_min_shear: f64,
    /// (`xsivoellmyminshear`) [m/s2]
    pub xsi_voellmy_min_shear: f64,
    /// (`tau0voellmyminshear`) \[Pa\]
    pub tau0_voellmy_min_shear: f64,
    /// (`mucoulomb`)
    pub mu_coulomb: f64,
    /// (`mucoulombminshear`)
    pub mu_coulomb_min_shear: f64,
    /// (`tau0coulombminshear`) \[Pa\]
    pub tau0_coulomb_min_shear: f64,
    /// compute the peak travel angle field `pta` (com1DFA resType `pta`)
    pub travel_angle: bool,
    // --- entrainment and resistance
    /// erosion energy; 0 = ploughing [J/kg] (`entEroEnergy`)
    pub ent_ero_energy: f64,
    /// energy to break the entrained snow per area [J/m2] (`entShearResistance`)
    pub ent_shear_resistance: f64,
    /// energy to compact the entrained snow per mass [J/kg] (`entDefResistance`)
    pub ent_def_resistance: f64,
    /// entrainable thickness where an ENT feature has none \[m\] (`entThIfMissingInShp`)
    pub ent_th_if_missing: f64,
    /// take each entrainment area's thickness from its `thickness` attribute (`entThFromFile`);
    /// false: `ent_th` for every area
    pub ent_th_from_file: bool,
    /// entrainment thickness for every area with `ent_th_from_file = false` \[m\] (`entTh`); unset = none
    pub ent_th: Option<f64>,
    /// 0: split particles that grew too heavy; 1: split and merge to keep the particles per kernel disc (`splitOption`)
    pub split_option: u8,
    /// splitOption 1: pieces per split (`nSplit`)
    pub n_split: usize,
    /// splitOption 1: split when fewer than this x nPPK particles per disc [-] (`cMinNPPK`)
    pub c_min_nppk: f64,
    /// splitOption 1: merge when more than this x nPPK particles per disc [-] (`cMaxNPPK`)
    pub c_max_nppk: f64,
    /// splitOption 1: no split below this x massPerPart [-] (`cMinMass`)
    pub c_min_mass: f64,
    /// splitOption 1: no merge above this x massPerPart [-] (`cMaxnMass`)
    pub c_max_n_mass: f64,
    /// split distance as fraction of the particle radius [-] (`distSplitPart`)
    pub dist_split_part: f64,
    /// resistance drag coefficient [-] (`cResH`)
    pub c_res_h: f64,
    /// detrainment on/off (`detrainment`)
    pub detrainment: bool,
    /// detrainment coefficient K \[Pa\] (`detK`)
    pub det_k: f64,
    /// below this flow velocity only detrainment acts [m/s] (`forestVMin`)
    pub forest_v_min: f64,
    /// below this flow thickness only detrainment acts \[m\] (`forestThMin`)
    pub forest_th_min: f64,
    /// above this flow velocity the forest has no effect [m/s] (`forestVMax`)
    pub forest_v_max: f64,
    /// above this flow thickness the forest has no effect \[m\] (`forestThMax`)
    pub forest_th_max: f64,
    // --- secondary release, dams, mountain snow cover
    /// use secondary release areas of Inputs/SECREL (`secRelArea`)
    pub sec_rel_area: bool,
    /// take each secondary area's thickness from its `thickness` attribute (`secondaryRelThFromFile`);
    /// false: `secondary_rel_th` for every area
    pub secondary_rel_th_from_file: bool,
    /// secondary release thickness where a feature has none, or for all with
    /// `secondary_rel_th_from_file = false` \[m\] (`secondaryRelTh`); unset = none
    pub secondary_rel_th: Option<f64>,
    /// use the dam of Inputs/DAM (`dam`)
    pub dam: bool,
    /// restitution coefficient of dam walls, 0..1 [-] (`restitutionCoefficient`)
    pub restitution_coefficient: f64,
    /// flow over a dam loses the speed to climb it, up to sqrt(2 g H) (`dissDam`)
    pub diss_dam: bool,
    /// MSC altitude model: snow cover thickness at the reference altitude (vertical) \[m\] (lawine)
    pub msc_ref_thickness: f64,
    /// MSC altitude model: reference altitude [m a.s.l.] (lawine)
    pub msc_ref_altitude: f64,
    /// MSC altitude model: thickness change per 100 m of altitude [m/100 m] (lawine)
    pub msc_gradient: f64,
    // --- release
    /// release thickness when a feature has none \[m\] (`relTh`); unset = none configured
    pub rel_th: Option<f64>,
    /// read thickness from the shapefile attribute (`relThFromFile`)
    pub rel_th_from_file: bool,
}

impl Default for Params {
    fn default() -> Self {
        let std = SamosCoeffs {
            mu: 0.155,
            tau0: 0.0,
            rs0: 0.222,
            kappa: 0.43,
            r: 0.05,
            b: 4.13,
        };
        Params {
            rho: 200.0,
            rho_ent: 100.0,
            grav_acc: 9.81,
            dt: 0.1,
            t_end: 400.0,
            cfl_time_stepping: false,
            c_max: 0.02,
            cfl: 0.0,
            stop_crit_type: StopCritType::KinEnergy,
            stop_crit: 0.01,
            u_flowing_threshold: 0.01,
            mesh_cell_size: 5.0,
            mesh_cell_size_threshold: 0.001,
            mass_per_particle_method: MassPerParticleMethod::MPPDH,
            mass_per_part: 1250.0,
            delta_th: 0.25,
            n_ppk0: 15.0,
            sph_kr0: 5.0,
            a_ppk: -1.5,
            init_part_dist_type: PartDistribution::Random,
            seed: 12345,
            threshold_mass_split: 1.5,
            threshold_point_in_poly: 0.001,
            pressure_method: PressureMethod::Sph,
            sph_option: 1,
            sph_kernel_radius: 0.0,
            min_r_kern: 0.001,
            visc_option: 1,
            subgrid_mixing_factor: 100.0,
            curv_acc_in_friction: 1,
            curv_acc_in_tangent: 0,
            curv_acc_in_gradient: 0,
            explicit_friction: 0,
            centered_position: 1,
            reprojection_iterations: 5,
            reproj_method_force: 2,
            reproj_method_position: 2,
            vel_mag_min: 1.0e-6,
            dep_min: 1.0e-6,
            frict_model: FrictionModel::SamosATAuto,
            vol_class_small: 25000.0,
            vol_class_medium: 60000.0,
            samosat: std,
            samosat_small: SamosCoeffs { mu: 0.22, ..std },
            samosat_medium: SamosCoeffs { mu: 0.17, ..std },
            mu_voellmy: 0.155,
            xsi_voellmy: 4000.0,
            mu_voellmy_min_shear: 0.155,
            xsi_voellmy_min_shear: 4000.0,
            tau0_voellmy_min_shear: 70.0,
            mu_coulomb: 0.155,
            mu_coulomb_min_shear: 0.155,
            tau0_coulomb_min_shear: 70.0,
            travel_angle: false,
            ent_ero_energy: 5000.0,
            ent_shear_resistance: 0.0,
            ent_def_resistance: 0.0,
            ent_th_if_missing: 0.3,
            ent_th_from_file: true,
            ent_th: None,
            split_option: 0,
            n_split: 2,
            c_min_nppk: 0.25,
            c_max_nppk: 2.5,
            c_min_mass: 0.25,
            c_max_n_mass: 5.0,
            dist_split_part: 0.41,
            c_res_h: 0.01,
            detrainment: true,
            det_k: 5.0,
            forest_v_min: 6.0,
            forest_th_min: 0.6,
            forest_v_max: 40.0,
            forest_th_max: 10.0,
            sec_rel_area: true,
            secondary_rel_th_from_file: true,
            secondary_rel_th: None,
            dam: true,
            restitution_coefficient: 1.0,
            diss_dam: true,
            msc_ref_thickness: 1.0,
            msc_ref_altitude: 2000.0,
            msc_gradient: 0.05,
            rel_th: None,
            rel_th_from_file: true,
        }
    }
}

/// A parameter with an invalid value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter `{key}` = {value}: {why}")]
pub struct ParamError {
    /// the parameter's key
    pub key: &'static str,
    /// the value given
    pub value: String,
    /// what is wrong with it
    pub why: &'static str,
}

impl Params {
    /// Kernel radius actually used \[m\].
    pub fn kernel_radius(&self) -> f64 {
        if self.sph_kernel_radius > 0.0 {
            self.sph_kernel_radius
        } else {
            self.mesh_cell_size
        }
    }

    /// Reject absurd values before a run.
    pub fn validate(&self) -> Result<(), ParamError> {
        fn pos(key: &'static str, v: f64) -> Result<(), ParamError> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(ParamError {
                    key,
                    value: v.to_string(),
                    why: "must be a finite number > 0",
                })
            }
        }
        fn nonneg(key: &'static str, v: f64) -> Result<(), ParamError> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(ParamError {
                    key,
                    value: v.to_string(),
                    why: "must be a finite number >= 0",
                })
            }
        }
        pos("rho", self.rho)?;
        pos("rho_ent", self.rho_ent)?;
        pos("grav_acc", self.grav_acc)?;
        pos("dt", self.dt)?;
        pos("t_end", self.t_end)?;
        pos("c_max", self.c_max)?;
        pos("mesh_cell_size", self.mesh_cell_size)?;
        pos("mass_per_part", self.mass_per_part)?;
        pos("delta_th", self.delta_th)?;
        pos("n_ppk0", self.n_ppk0)?;
        pos("sph_kr0", self.sph_kr0)?;
        nonneg("sph_kernel_radius", self.sph_kernel_radius)?;
        nonneg("stop_crit", self.stop_crit)?;
        if self.stop_crit >= 1.0 {
            return Err(ParamError {
                key: "stop_crit",
                value: self.stop_crit.to_string(),
                why: "is a fraction of the running maximum and must be < 1 (0.01 to 0.03 are usual)",
            });
        }
        nonneg("u_flowing_threshold", self.u_flowing_threshold)?;
        nonneg("subgrid_mixing_factor", self.subgrid_mixing_factor)?;
        pos("threshold_mass_split", self.threshold_mass_split)?;
        nonneg("threshold_point_in_poly", self.threshold_point_in_poly)?;
        pos("vel_mag_min", self.vel_mag_min)?;
        for (k, v) in [
            ("ent_ero_energy", self.ent_ero_energy),
            ("ent_th_if_missing", self.ent_th_if_missing),
            ("ent_shear_resistance", self.ent_shear_resistance),
            ("ent_def_resistance", self.ent_def_resistance),
            ("dist_split_part", self.dist_split_part),
            ("c_min_nppk", self.c_min_nppk),
            ("c_max_nppk", self.c_max_nppk),
            ("c_min_mass", self.c_min_mass),
            ("c_max_n_mass", self.c_max_n_mass),
            ("c_res_h", self.c_res_h),
            ("det_k", self.det_k),
            ("forest_v_min", self.forest_v_min),
            ("forest_th_min", self.forest_th_min),
            ("forest_v_max", self.forest_v_max),
            ("forest_th_max", self.forest_th_max),
        ] {
            nonneg(k, v)?;
        }
        pos("dep_min", self.dep_min)?;
        if self.dt > self.t_end {
            return Err(ParamError {
                key: "dt",
                value: self.dt.to_string(),
                why: "must not exceed t_end",
            });
        }
        if self.split_option > 1 {
            return Err(ParamError {
                key: "split_option",
                value: self.split_option.to_string(),
                why: "must be 0 (split heavy particles) or 1 (split and merge)",
            });
        }
        if self.n_split < 2 {
            return Err(ParamError {
                key: "n_split",
                value: self.n_split.to_string(),
                why: "must be at least 2",
            });
        }
        if self.sph_option > 3 {
            return Err(ParamError {
                key: "sph_option",
                value: self.sph_option.to_string(),
                why: "must be 0, 1, 2 or 3",
            });
        }
        for (k, v) in [
            ("visc_option", self.visc_option),
            ("curv_acc_in_friction", self.curv_acc_in_friction),
            ("curv_acc_in_tangent", self.curv_acc_in_tangent),
            ("curv_acc_in_gradient", self.curv_acc_in_gradient),
            ("explicit_friction", self.explicit_friction),
            ("centered_position", self.centered_position),
        ] {
            if v > 1 {
                return Err(ParamError {
                    key: k,
                    value: v.to_string(),
                    why: "must be 0 or 1",
                });
            }
        }
        for (k, v, why) in [
            (
                "reproj_method_force",
                self.reproj_method_force,
                "must be 2 (SamosAT, along the normal: com1DFA's default) or 0 (vertical); com1DFA's 1 (`reprojMethodForce = 1`, distance-conserving) is not supported by lawine",
            ),
            (
                "reproj_method_position",
                self.reproj_method_position,
                "must be 2 (SamosAT, along the normal: com1DFA's default) or 0 (vertical); com1DFA's 1 (`reprojMethodPosition = 1`, distance-conserving) is not supported by lawine",
            ),
        ] {
            if v != 0 && v != 2 {
                return Err(ParamError {
                    key: k,
                    value: v.to_string(),
                    why,
                });
            }
        }
        for (k, c) in [
            ("samosat", &self.samosat),
            ("samosat_small", &self.samosat_small),
            ("samosat_medium", &self.samosat_medium),
        ] {
            if !(c.mu >= 0.0 && c.tau0 >= 0.0 && c.rs0 >= 0.0 && c.kappa > 0.0 && c.r > 0.0 && c.b.is_finite()) {
                return Err(ParamError {
                    key: k,
                    value: format!("{c:?}"),
                    why: "mu, tau0, rs0 >= 0 and kappa, r > 0 required",
                });
            }
        }
        for (k, v) in [
            ("mu_voellmy", self.mu_voellmy),
            ("mu_voellmy_min_shear", self.mu_voellmy_min_shear),
            ("mu_coulomb", self.mu_coulomb),
            ("mu_coulomb_min_shear", self.mu_coulomb_min_shear),
            ("tau0_voellmy_min_shear", self.tau0_voellmy_min_shear),
            ("tau0_coulomb_min_shear", self.tau0_coulomb_min_shear),
        ] {
            nonneg(k, v)?;
        }
        pos("xsi_voellmy", self.xsi_voellmy)?;
        pos("xsi_voellmy_min_shear", self.xsi_voellmy_min_shear)?;
        if let Some(t) = self.rel_th {
            pos("rel_th", t)?;
        }
        nonneg("cfl", self.cfl)?;
        if let Some(t) = self.secondary_rel_th {
            pos("secondary_rel_th", t)?;
        }
        if let Some(t) = self.ent_th {
            nonneg("ent_th", t)?;
        }
        if !(0.0..=1.0).contains(&self.restitution_coefficient) {
            return Err(ParamError {
                key: "restitution_coefficient",
                value: self.restitution_coefficient.to_string(),
                why: "must be between 0 and 1",
            });
        }
        nonneg("msc_ref_thickness", self.msc_ref_thickness)?;
        if !self.msc_ref_altitude.is_finite() || !self.msc_gradient.is_finite() {
            return Err(ParamError {
                key: "msc_gradient",
                value: self.msc_gradient.to_string(),
                why: "msc_ref_altitude and msc_gradient must be finite",
            });
        }
        Ok(())
    }
}
