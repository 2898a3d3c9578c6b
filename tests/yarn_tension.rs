//! Twisted-yarn tension with the line solver: exterior fibers carry less tension than interior
//! ones, and the yarn modulus falls with twist (compared with E_f cos²α_s).

use fibermech::bridge::output::report::StudyOutput;
use fibermech::bridge::study::parse_case;
use fibermech::bridge::study::record::Recorder;
use fibermech::bridge::study::run_case;
use std::path::Path;

fn yarn(twist: f64, contact: bool) -> StudyOutput {
    let contact = if contact {
        "[contact]\npenalty_stiffness = 1e9\nmu_static = 0.2\nmu_kinetic = 0.2\n"
    } else {
        ""
    };
    let text = format!(
        "name = \"y\"\nrepresentation = \"line\"\n[[material]]\nname = \"kynol\"\nyoungs_modulus = 3.8e9\nshear_modulus = 1.4e9\ndensity = 1270.0\n\
         [geometry]\nkind = \"yarn\"\nlength = 4e-4\nfibers = 7\nradius = 7e-6\nmaterial = \"kynol\"\npacking_fraction = 0.6\ntwist = {twist}\nsegment_length = 1e-5\n\
         {contact}[test]\nkind = \"yarn_tension\"\nstrain = 0.01\nsteps = 2\n"
    );
    let case = parse_case(&text, Path::new("yarn.toml")).unwrap();
    run_case(&case, &mut Recorder::silent()).unwrap()
}

#[test]
fn exterior_fibers_carry_less_tension_and_the_modulus_falls_with_twist() {
    let mut moduli = Vec::new();
    for twist in [0.0, 2000.0, 4000.0] {
        let out = yarn(twist, twist == 2000.0);
        let fibers = out.summary["fibers"].as_array().unwrap();
        let (centre, outer): (Vec<_>, Vec<_>) = fibers
            .iter()
            .partition(|f| f["radius_position_m"].as_f64().unwrap() < 1e-6);
        let t_centre = centre[0]["tension_n"].as_f64().unwrap();
        for f in &outer {
            let t = f["tension_n"].as_f64().unwrap();
            if twist > 0.0 {
                assert!(
                    t < t_centre,
                    "twist {twist}: outer {t} vs centre {t_centre}"
                );
                assert!(f["length_ratio"].as_f64().unwrap() > 1.0);
            }
        }
        moduli.push(out.get("yarn_modulus_pa").unwrap());
    }
    assert!((moduli[0] / 3.8e9 - 1.0).abs() < 1e-6, "{moduli:?}");
    assert!(moduli[1] < moduli[0] && moduli[2] < moduli[1], "{moduli:?}");
}
