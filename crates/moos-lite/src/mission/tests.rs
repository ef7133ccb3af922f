use super::*;

const BENCH: &str = r#"
// a bench mission
ServerHost = localhost
ServerPort = 9100      // trailing comment
Community  = auv1
MOOSTimeWarp = 10
define: SPEED = 1.5

ProcessConfig = ANTLER
{
  Run = MOOSDB    @ NewConsole = false
  Run = pGuideDCF @ NewConsole = false ~ pGuideDCF_A
}

ProcessConfig = pGuideDCF_A
{
  AppTick   = 10
  speed     = ${SPEED}
  label     = "a // b"   // the quoted slashes stay
  waypoints = pts={0,0:10,5}
}
"#;

fn parse(text: &str) -> Result<Mission, MissionError> {
    super::parse::parse(text, Path::new("test.moos"), |_| None)
}

#[test]
fn globals_blocks_and_comments() {
    let m = parse(BENCH).unwrap();
    assert_eq!(m.server_host(), "localhost");
    assert_eq!(m.server_port().unwrap(), 9100);
    assert_eq!(m.community(), "auv1");
    assert_eq!(m.time_warp().unwrap(), 10.0);
    let antler = m.block("antler").unwrap();
    let runs: Vec<_> = antler.all("run").map(|e| e.value.as_str()).collect();
    assert_eq!(
        runs,
        [
            "MOOSDB    @ NewConsole = false",
            "pGuideDCF @ NewConsole = false ~ pGuideDCF_A"
        ]
    );
    let g = m.block("pGuideDCF_A").unwrap();
    assert_eq!(g.get_f64("apptick").unwrap(), Some(10.0));
    assert_eq!(g.get_f64("SPEED").unwrap(), Some(1.5));
    assert_eq!(g.get_str("label"), Some("\"a // b\""));
    assert_eq!(g.get_str("waypoints"), Some("pts={0,0:10,5}"));
    assert_eq!(g.get("speed").unwrap().at.line, 18);
}

#[test]
fn brace_on_the_same_line() {
    let m = parse("ProcessConfig = uX {\n a = 1\n}\n").unwrap();
    assert_eq!(m.block("uX").unwrap().get_str("a"), Some("1"));
}

#[test]
fn value_splits_at_the_first_equals() {
    let m = parse("ProcessConfig = uX\n{\n start_pos = x=1,y=2\n}\n").unwrap();
    assert_eq!(m.block("uX").unwrap().get_str("start_pos"), Some("x=1,y=2"));
}

#[test]
fn unknown_keys_are_listed() {
    let m = parse(BENCH).unwrap();
    let g = m.block("pGuideDCF_A").unwrap();
    let unknown: Vec<_> = g
        .unknown_keys(&["AppTick", "speed", "label"])
        .map(|e| e.key.as_str())
        .collect();
    assert_eq!(unknown, ["waypoints"]);
}

#[test]
fn env_fallback_for_macros() {
    let m = super::parse::parse("Community = ${VEHICLE}\n", Path::new("t.moos"), |n| {
        (n == "VEHICLE").then(|| "henry".to_string())
    })
    .unwrap();
    assert_eq!(m.community(), "henry");
}

fn err_line(text: &str) -> (usize, String) {
    let e = parse(text).unwrap_err();
    let line = e.location().expect("error has a location").line;
    (line, e.to_string())
}

#[test]
fn unterminated_block_names_its_opening_line() {
    let (line, msg) = err_line("A = 1\nProcessConfig = uX\n{\n a = 1\n");
    assert_eq!(line, 2);
    assert!(
        msg.contains("test.moos:2") && msg.contains("uX") && msg.contains("hint"),
        "{msg}"
    );
    let (line, _) = err_line("ProcessConfig = uX\n{\n a = 1\nProcessConfig = uY\n{\n}\n");
    assert_eq!(line, 1);
}

#[test]
fn undefined_macro_names_line_and_name() {
    let (line, msg) = err_line("\n\nServerPort = ${PORT}\n");
    assert_eq!(line, 3);
    assert!(
        msg.contains("${PORT}") && msg.contains("define: PORT"),
        "{msg}"
    );
}

/// Defines that double one another would make a gigabyte of text in thirty lines: the reader
/// stops where the macros' text passes its bound, at that line, and a file that stays under
/// it reads.
#[test]
fn macros_that_multiply_are_refused_at_their_line() {
    let mut text = String::from("define: A0 = xxxxxxxx\n");
    for k in 1..30 {
        text.push_str(&format!("define: A{k} = ${{A{}}}${{A{}}}\n", k - 1, k - 1));
    }
    text.push_str("Key = ${A29}\n");
    let (line, msg) = err_line(&text);
    // 8·2^k bytes at define k, and the defines' sum passes 16 MiB at k = 21 (line 22)
    assert_eq!(line, 22, "{msg}");
    assert!(msg.contains("${A20}") && msg.contains("16 MiB"), "{msg}");
    let under: String = text.lines().take(15).map(|l| format!("{l}\n")).collect();
    let m = parse(&format!("{under}Key = ${{A14}}\n")).unwrap();
    assert_eq!(m.global("Key").unwrap().value.len(), 8 << 14);
}

#[test]
fn bad_numbers_name_the_key() {
    let m =
        parse("ServerPort = nine\nMOOSTimeWarp = -2\nProcessConfig = uX\n{\n AppTick = fast\n}\n")
            .unwrap();
    let e = m.server_port().unwrap_err().to_string();
    assert!(
        e.contains("test.moos:1") && e.contains("ServerPort") && e.contains("nine"),
        "{e}"
    );
    let e = m.time_warp().unwrap_err().to_string();
    assert!(
        e.contains("test.moos:2") && e.contains("MOOSTimeWarp"),
        "{e}"
    );
    let e = m
        .block("uX")
        .unwrap()
        .get_f64("apptick")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("test.moos:5") && e.contains("AppTick") && e.contains("fast"),
        "{e}"
    );
    let m = parse("ServerPort = 70000\n").unwrap();
    assert!(m.server_port().is_err());
}

#[test]
fn lines_that_are_not_key_value() {
    let (line, msg) = err_line("ServerPort = 9000\nthis is not a pair\n");
    assert_eq!(line, 2);
    assert!(msg.contains("key = value"), "{msg}");
    assert_eq!(err_line("}\n").0, 1);
    assert_eq!(err_line("ProcessConfig = uX\n a = 1\n").0, 2);
    assert_eq!(err_line("ProcessConfig =\n{\n}\n").0, 1);
    assert_eq!(err_line("#ifdef X\n").0, 1);
    assert_eq!(
        err_line("ProcessConfig = uX\n{\n}\nProcessConfig = ux\n{\n}\n").0,
        4
    );
}

/// `#` is no comment to the C++ MOOS reader (`CMOOSFileReader`): a line such as
/// `#BUTTON_FOUR = MSG_TEST # ...`, which MOOS-IvP's u6_alpha shoreside keeps after nsplug, is
/// the key `#BUTTON_FOUR`. The mission loads, and the app whose block it is warns of the key.
/// nsplug's own directives mean an unexpanded template, and are an error.
#[test]
fn a_hash_line_is_a_key_as_in_moos_and_nsplug_directives_are_refused() {
    let m = parse(
        "#Community = x\nProcessConfig = pMarineViewer\n{\n  BUTTON_THREE = PERMUTE-NOW   # UTS_FORWARD=0\n  #BUTTON_FOUR  = MSG_TEST # NODE_MESSAGE=src_node=ike\n}\n",
    )
    .unwrap();
    assert_eq!(m.community(), "#1", "`#Community` is not `Community`");
    let b = m.block("pMarineViewer").unwrap();
    assert_eq!(
        b.get_str("BUTTON_THREE"),
        Some("PERMUTE-NOW   # UTS_FORWARD=0")
    );
    assert_eq!(
        b.get_str("#BUTTON_FOUR"),
        Some("MSG_TEST # NODE_MESSAGE=src_node=ike")
    );
    assert_eq!(b.unknown_keys(&["BUTTON_THREE"]).count(), 1);
    for (text, word) in [
        ("#ifdef VNAME\n", "#ifdef"),
        ("A = 1\n  #ENDIF\n", "#ENDIF"),
        ("#define X 3\n", "#define"),
    ] {
        let (_, msg) = err_line(text);
        assert!(
            msg.contains(&format!("`{word}` is an nsplug directive"))
                && msg.contains("nsplug meta.moos"),
            "{msg}"
        );
    }
    let (_, msg) = err_line("<tag><origin_warp>\nMOOSTimeWarp = $(WARP)\n");
    assert!(msg.contains("nsplug plug file"), "{msg}");
    let (line, msg) = err_line("A = 1\n#include plugs.moos <origin_warp>\n");
    assert_eq!(line, 2);
    assert!(
        msg.contains("under a tag, as nsplug does") && msg.contains("nsplug first"),
        "{msg}"
    );
}

#[test]
fn missing_block_names_the_file() {
    let m = parse(BENCH).unwrap();
    let e = m.require_block("uSimAUV").unwrap_err().to_string();
    assert!(e.contains("test.moos") && e.contains("uSimAUV"), "{e}");
}

#[test]
fn includes_are_read_relative_to_the_file() {
    let dir = scratch::Scratch::new("moos-mission-test");
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    std::fs::write(
        dir.join("sub/common.moos"),
        "define: PORT = 9200\nCommunity = shared\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("main.moos"),
        "#include \"sub/common.moos\"\nServerPort = ${PORT}\n",
    )
    .unwrap();
    std::fs::write(dir.join("loop.moos"), "#include loop.moos\n").unwrap();
    std::fs::write(dir.join("missing.moos"), "\n#include nothere.moos\n").unwrap();
    let m = Mission::load(dir.join("main.moos")).unwrap();
    assert_eq!(m.server_port().unwrap(), 9200);
    assert_eq!(
        m.global("Community").unwrap().at.file,
        dir.join("sub/common.moos")
    );
    assert!(Mission::load(dir.join("loop.moos")).is_err());
    let e = Mission::load(dir.join("missing.moos")).unwrap_err();
    assert_eq!(e.location().unwrap().line, 2);
    assert!(matches!(
        Mission::load(dir.join("absent.moos")),
        Err(MissionError::Io { .. })
    ));
}

#[test]
fn text_that_is_not_utf8_is_an_error_at_its_line() {
    let dir = scratch::Scratch::new("moos-mission-utf8");
    std::fs::write(
        dir.join("bad.moos"),
        b"ServerPort = 9000\nCommunity = a\xffb\n",
    )
    .unwrap();
    std::fs::write(dir.join("inc.moos"), "\n\n#include bad.moos\n").unwrap();
    let e = Mission::load(dir.join("bad.moos")).unwrap_err();
    assert_eq!(e.location().unwrap().line, 2);
    let s = e.to_string();
    assert!(
        s.contains("bad.moos:2")
            && s.contains("0xff")
            && s.contains("hint: save the file as UTF-8"),
        "{s}"
    );
    // In an included file, the error is at the included file's line.
    let e = Mission::load(dir.join("inc.moos")).unwrap_err().to_string();
    assert!(e.contains("bad.moos:2"), "{e}");
}

#[test]
fn every_error_class_has_a_hint() {
    let cases = [
        "ProcessConfig = A\n{\n x = 1\n",
        "x = ${NOPE_NOT_SET_ANYWHERE}\n",
        "#include\n",
        "#define X\n",
        "}\n",
        "just words\n",
        "ProcessConfig = A\nx = 1\n",
    ];
    for text in cases {
        let s = parse(text).unwrap_err().to_string();
        assert!(
            s.contains("test.moos:") && s.contains("(hint: "),
            "{text:?}: {s}"
        );
    }
    let m = parse("ServerPort = many\n").unwrap();
    let s = m.server_port().unwrap_err().to_string();
    assert!(s.contains("test.moos:1") && s.contains("(hint: "), "{s}");
    let s = m.require_block("pX").unwrap_err().to_string();
    assert!(s.contains("test.moos") && s.contains("(hint: "), "{s}");
    let s = Mission::load("/nonexistent/m.moos")
        .unwrap_err()
        .to_string();
    assert!(s.contains("(hint: "), "{s}");
}
