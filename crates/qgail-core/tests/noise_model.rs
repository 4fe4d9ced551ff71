//! The `--noise` parser: arbitrary bytes and token soups give a model or an error, never a
//! panic; every valid model prints to a text that parses back to it; the method parser too.

use proptest::prelude::*;
use qgail_core::noise::{Method, NoiseModel, Rates};

fn token() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("depolarizing".to_string()),
        Just("amplitude-damping".to_string()),
        Just("readout".to_string()),
        Just("none".to_string()),
        Just(":".to_string()),
        Just(",".to_string()),
        Just("/".to_string()),
        Just(" ".to_string()),
        (-2.0..2.0f64).prop_map(|v| v.to_string()),
        "[a-z0-9.eE+-]{0,4}",
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn parser_never_panics_on_bytes(bytes in prop::collection::vec(any::<u8>(), 0..200)) {
        let text = String::from_utf8_lossy(&bytes);
        let _ = NoiseModel::parse(&text);
        let _ = Method::parse(&text);
    }

    #[test]
    fn parser_never_panics_on_token_soup(tokens in prop::collection::vec(token(), 0..12)) {
        let text = tokens.concat();
        if let Ok(m) = NoiseModel::parse(&text) {
            for r in [m.depolarizing().one_qubit, m.depolarizing().two_qubit, m.readout()] {
                prop_assert!((0.0..=1.0).contains(&r), "{} accepted with a rate {}", text, r);
            }
        }
    }

    #[test]
    fn valid_models_print_and_parse_back(
        d in (0.0..=1.0f64, 0.0..=1.0f64),
        g in (0.0..=1.0f64, 0.0..=1.0f64),
        r in 0.0..=1.0f64,
        keep in (any::<bool>(), any::<bool>(), any::<bool>()),
    ) {
        let pick = |on: bool, v: f64| if on { v } else { 0.0 };
        let m = NoiseModel::new(
            Rates { one_qubit: pick(keep.0, d.0), two_qubit: pick(keep.0, d.1) },
            Rates { one_qubit: pick(keep.1, g.0), two_qubit: pick(keep.1, g.1) },
            pick(keep.2, r),
        ).unwrap();
        prop_assert_eq!(NoiseModel::parse(&m.to_string()).unwrap(), m);
    }
}
