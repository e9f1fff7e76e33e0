//! Bad-input classes of configuration: keys, values, the ini and --set.

use super::inputs::*;
use super::Case;
use lawine::RunOpts;
use std::path::Path;

pub(crate) fn cases() -> Vec<Case> {
    vec![
        case!(
            "unknown --set key",
            |d, r| set(&["no_such_key=1"]),
            ["--set", "no_such_key", "no such key"]
        ),
        case!("--set without =", |d, r| set(&["stop_crit"]), ["--set", "key=value"]),
        case!("value of the wrong type", |d, r| set(&["stop_crit=\"high\""]), ["stop_crit"]),
        case!("parameter out of range", |d, r| set(&["stop_crit=5"]), ["stop_crit"]),
        case!("absurd mesh cell size", |d, r| set(&["mesh_cell_size=-5"]), ["mesh_cell_size"]),
        case!(
            "unknown friction model",
            |d, r| set(&["frict_model=Sticky"]),
            ["frict_model", "Sticky"]
        ),
        case!(
            "unknown simulation type",
            |d, r| set(&["sim_type_list=[\"fast\"]"]),
            ["sim_type_list", "fast"]
        ),
        case!(
            "lawine.toml that is not TOML",
            |d, r| {
                write(&d.join("lawine.toml"), b"stop_crit = = 2\n");
                quiet()
            },
            ["lawine.toml"]
        ),
        case!(
            "lawine.toml value of the wrong type",
            |d, r| {
                write(&d.join("lawine.toml"), b"stop_crit = \"high\"\n");
                quiet()
            },
            ["lawine.toml", "stop_crit"]
        ),
        case!(
            "--config file that does not exist",
            |d, r| RunOpts {
                config: Some(r.join("missing.toml")),
                ..quiet()
            },
            ["missing.toml", "cannot read"]
        ),
        case!(
            "--ini file that does not exist",
            |d, r| RunOpts {
                ini: Some(r.join("missing.ini")),
                ..quiet()
            },
            ["missing.ini", "cannot read"]
        ),
        case!(
            ".ini line without =",
            |d, r| {
                write(&r.join("x_com1DFACfg.ini"), b"[GENERAL]\nmuvoellmy 0.2\n");
                RunOpts {
                    ini: Some(r.join("x_com1DFACfg.ini")),
                    ..quiet()
                }
            },
            ["x_com1DFACfg.ini", "line 2"]
        ),
        case!(
            ".ini section without ]",
            |d, r| {
                write(&r.join("x_com1DFACfg.ini"), b"[GENERAL\nmuvoellmy = 0.2\n");
                RunOpts {
                    ini: Some(r.join("x_com1DFACfg.ini")),
                    ..quiet()
                }
            },
            ["x_com1DFACfg.ini", "line 1"]
        ),
        case!(
            ".ini value that does not parse",
            |d, r| {
                write(&r.join("x_com1DFACfg.ini"), b"[GENERAL]\nmuvoellmy = zero point two\n");
                RunOpts {
                    ini: Some(r.join("x_com1DFACfg.ini")),
                    ..quiet()
                }
            },
            ["x_com1DFACfg.ini", "muvoellmy"]
        ),
        // found while writing the fuzz targets: both aborted lawine (an allocation of 800 GB)
        case!(
            "variation of more than 10 000 steps",
            |d, r| {
                write(&r.join("x_com1DFACfg.ini"), b"[GENERAL]\nrelThPercentVariation = 50$99999999999\n");
                RunOpts {
                    ini: Some(r.join("x_com1DFACfg.ini")),
                    ..quiet()
                }
            },
            ["relThPercentVariation", "1 to 10000"]
        ),
        case!(
            "variations making more than 10 000 simulations",
            |d, r| {
                write(
                    &r.join("x_com1DFACfg.ini"),
                    b"[GENERAL]\nmusamosat = 0.1:0.3:200\nrelThRangeVariation = 0.5$100\n",
                );
                RunOpts {
                    ini: Some(r.join("x_com1DFACfg.ini")),
                    ..quiet()
                }
            },
            ["variations make", "200 x 100", "10000"]
        ),
        case!(
            "malformed --t-steps",
            |d, r| RunOpts {
                t_steps: Some("every minute".into()),
                ..quiet()
            },
            ["--t-steps"]
        ),
        case!(
            "release scenario not found",
            |d, r| set(&["release_scenario=[\"relX\"]"]),
            ["REL", "relX", "not found", "available: rel"]
        ),
        case!(
            "release scenario naming a path out (../)",
            |d, r| set(&["release_scenario=[\"../../outside/rel\"]"]),
            ["../../outside/rel", "not found"]
        ),
        case!(
            "release scenario naming an absolute path",
            |d, r| set(&["release_scenario=[\"/etc/passwd\"]"]),
            ["/etc/passwd", "not found"]
        ),
    ]
}
