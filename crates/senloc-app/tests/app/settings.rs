//! The one settings builder: the settings `locate`'s flags give and those the station's
//! config JSON gives are the same settings, to the bit, with the same locator options and
//! record of the run; every range and rule refuses by the field it names.

use senloc_app::settings::{FieldSettings, LossName, MethodName};

/// What `senloc locate --temperature 5 --origin 55.5,12.25 --ground-alt 12.5 --loss huber
/// --bias 3.5` gives: each flag's value in its field, as the CLI fills them.
fn from_flags() -> FieldSettings {
    FieldSettings {
        sound_speed_m_s: None,
        temperature_c: Some(5.0),
        origin: Some([55.5, 12.25]),
        ground_alt_m: Some(12.5),
        method: MethodName::Ml,
        loss: LossName::Huber,
        bias_deg: Some(3.5),
        estimate_wind: false,
    }
}

/// The same field as the station's `PUT /v1/config` takes it and its export writes it to
/// `config.json`.
const STATION_CONFIG: &str = r#"{
  "temperature_c": 5,
  "origin": [55.5, 12.25],
  "ground_alt_m": 12.5,
  "method": "ml",
  "loss": "huber",
  "bias_deg": 3.5
}"#;

#[test]
fn flags_and_the_station_config_build_the_same_settings() {
    let flags = from_flags();
    flags.validate().unwrap();
    let station = FieldSettings::parse(STATION_CONFIG, "config.json").unwrap();
    assert_eq!(flags, station);
    // The locator options and the record of the run they give, field by field.
    let (a, b) = (flags.settings(), station.settings());
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    let (la, lb) = (flags.load_options(), station.load_options());
    assert_eq!(format!("{la:?}"), format!("{lb:?}"));
    assert_eq!(la.origin, Some((55.5, 12.25)));
    assert_eq!(la.ground_alt, Some(12.5));
    assert_eq!(
        serde_json::to_value(a.run_meta(&la)).unwrap(),
        serde_json::to_value(b.run_meta(&lb)).unwrap()
    );
    // The bias as given, in radians; the speed of sound the report's rule gives at 5 C.
    assert_eq!(a.ml.bias, senloc_core::BiasMode::Given(3.5f64.to_radians()));
    assert!((a.sound_speed() - (331.36 + 0.6096 * 5.0)).abs() < 1e-12);
    assert_eq!(a.temperature_c, Some(5.0));
    // What the station's export writes, read back, is the same again.
    let written = serde_json::to_string_pretty(&station).unwrap();
    assert_eq!(
        FieldSettings::parse(&written, "config.json").unwrap(),
        flags
    );
}

#[test]
fn no_settings_are_locates_defaults() {
    let none = FieldSettings::parse("{}", "config.json").unwrap();
    assert_eq!(none, FieldSettings::default());
    let s = none.settings();
    assert_eq!(s.method, senloc_app::Method::Ml);
    // 15 C: 340.504 m/s by the report's rule.
    assert!((s.sound_speed() - senloc_testkit::C_15C).abs() < 1e-9);
    assert_eq!(s.ml.bias, senloc_core::BiasMode::Estimate);
    assert_eq!(s.temperature_c, None);
}

#[test]
fn every_range_and_rule_refuses_by_its_field() {
    let bad = |f: FieldSettings| f.validate().unwrap_err().field;
    let base = FieldSettings::default;
    for (f, field) in [
        (
            FieldSettings {
                sound_speed_m_s: Some(199.0),
                ..base()
            },
            "sound_speed_m_s",
        ),
        (
            FieldSettings {
                sound_speed_m_s: Some(2001.0),
                ..base()
            },
            "sound_speed_m_s",
        ),
        (
            FieldSettings {
                temperature_c: Some(70.5),
                ..base()
            },
            "temperature_c",
        ),
        (
            FieldSettings {
                ground_alt_m: Some(f64::NAN),
                ..base()
            },
            "ground_alt_m",
        ),
        (
            FieldSettings {
                bias_deg: Some(720.5),
                ..base()
            },
            "bias_deg",
        ),
        (
            FieldSettings {
                origin: Some([91.0, 0.0]),
                ..base()
            },
            "origin",
        ),
        // Both ways of giving the speed of sound at once.
        (
            FieldSettings {
                sound_speed_m_s: Some(340.0),
                temperature_c: Some(15.0),
                ..base()
            },
            "temperature_c",
        ),
        // The 1975 method has no loss.
        (
            FieldSettings {
                method: MethodName::Classic,
                loss: LossName::Cauchy,
                ..base()
            },
            "loss",
        ),
    ] {
        assert_eq!(bad(f.clone()), field, "{f:?}");
    }
    // The edges are in.
    for c in [200.0, 2000.0, f64::INFINITY] {
        let f = FieldSettings {
            sound_speed_m_s: Some(c),
            ..base()
        };
        assert!(f.validate().is_ok(), "{c}");
    }
    // In a file, the error names the line of the field.
    let text = "{\n  \"method\": \"ml\",\n  \"bias_deg\": 800\n}";
    let e = FieldSettings::parse(text, "config.json").unwrap_err();
    assert!(e.starts_with("config.json: line 3: bias_deg: "), "{e}");
    // A field the settings do not have is refused, not ignored.
    let e = FieldSettings::parse("{\"sound_speed\": 340}", "config.json").unwrap_err();
    assert!(e.contains("line 1"), "{e}");
}
