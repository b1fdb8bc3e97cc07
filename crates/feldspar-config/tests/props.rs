//! `parse_str` never panics: on arbitrary text, on random edits and truncations of the
//! examples, and on arbitrary overrides. It returns Ok or Err, and errors are one line.

use feldspar_config::{examples, parse_str};
use proptest::prelude::*;

fn check(text: &str, overrides: &[String]) {
    match parse_str(text, "fuzz.toml", overrides) {
        Ok(c) => {
            // Whatever loads also round-trips.
            let again = parse_str(&c.to_toml_string(), "w.toml", &[]).expect("written form loads");
            assert_eq!(c, again);
        }
        Err(e) => {
            let m = e.to_string();
            assert!(!m.contains('\n'), "multi-line error: {m:?}");
            assert!(m.starts_with("fuzz.toml: "), "{m}");
        }
    }
}

#[derive(Debug, Clone)]
enum Edit {
    Set(usize, u8),
    Insert(usize, u8),
    Delete(usize),
    Truncate(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    // Bytes that matter to TOML and to the unit parser, plus anything.
    let byte = prop_oneof![
        3 => prop::sample::select(b"[]{}=\"'.,#\n 0123456789-+eE_minfa".to_vec()),
        1 => any::<u8>(),
    ];
    prop_oneof![
        (any::<usize>(), byte.clone()).prop_map(|(i, b)| Edit::Set(i, b)),
        (any::<usize>(), byte).prop_map(|(i, b)| Edit::Insert(i, b)),
        any::<usize>().prop_map(Edit::Delete),
        any::<usize>().prop_map(Edit::Truncate),
    ]
}

fn apply(mut bytes: Vec<u8>, edits: &[Edit]) -> String {
    for e in edits {
        let n = bytes.len().max(1);
        match *e {
            Edit::Set(i, b) if !bytes.is_empty() => bytes[i % n] = b,
            Edit::Insert(i, b) => bytes.insert(i % (bytes.len() + 1), b),
            Edit::Delete(i) if !bytes.is_empty() => {
                bytes.remove(i % n);
            }
            Edit::Truncate(i) => bytes.truncate(i % (bytes.len() + 1)),
            _ => {}
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn arbitrary_text(text in any::<String>()) {
        check(&text, &[]);
    }

    #[test]
    fn toml_like_text(text in r#"([a-z_.]{1,12} *= *("[0-9.e+-]{0,6} ?[a-zµ°/^0-9]{0,6}"|[0-9.e+-]{1,8}|inf|nan|true|\[\]|\{\})\n|\[[a-z_.]{1,20}\]\n){0,12}"#) {
        check(&text, &[]);
    }

    #[test]
    fn mutated_examples(which in 0usize..16, edits in prop::collection::vec(edit(), 1..8)) {
        let all = examples();
        let text = all[which % all.len()].2;
        check(&apply(text.as_bytes().to_vec(), &edits), &[]);
    }

    #[test]
    fn arbitrary_overrides(
        which in 0usize..16,
        overrides in prop::collection::vec(
            prop_oneof![
                any::<String>(),
                r"[a-z_]{1,10}(\.[a-z_]{1,16}){0,3} ?= ?[ -~]{0,12}",
            ],
            0..4,
        ),
    ) {
        let all = examples();
        check(all[which % all.len()].2, &overrides);
    }
}
