//! The plotting library every HTML page of the bench embeds: Apache ECharts, vendored at a
//! pinned version (`echarts-6.1.0.min.js`, the npm package's `dist/echarts.min.js`, licence
//! and notice beside it) so that a report is one self-contained file that works offline.
//!
//! `scripts/vendor-echarts.sh` fetches the same file from the npm registry and checks it
//! against [`ECHARTS_SHA256`]; a test checks the embedded copy against it too.

/// The ECharts version embedded.
pub const ECHARTS_VERSION: &str = "6.1.0";

/// The minified library, as published.
pub const ECHARTS_JS: &str = include_str!("echarts-6.1.0.min.js");

/// SHA-256 of [`ECHARTS_JS`], as published in the npm package.
pub const ECHARTS_SHA256: &str = "b66b25aeb4df84e33199dc21694014d336d222cbd9deb0e5a7c14bd6aa0d0fd0";

/// The library as one inline `<script>` element.
pub fn script_element() -> String {
    // The published file holds no `</script`; the test below keeps it that way.
    format!("<script>/* ECharts {ECHARTS_VERSION}, Apache-2.0 */\n{ECHARTS_JS}\n</script>")
}

/// `json` made safe to place inside an inline `<script>` element: `<` is written `\u003c`
/// (valid JSON and JavaScript), so no string in the data can close the element or open a
/// comment.
pub fn json_for_script(json: &str) -> String {
    json.replace('<', "\\u003c")
}

/// `s` as HTML text or attribute content (`&`, `<`, `>`, `"` escaped).
pub fn escape_html(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use sha2::{Digest, Sha256};

    #[test]
    fn the_embedded_library_is_the_pinned_release() {
        let digest = Sha256::digest(ECHARTS_JS.as_bytes());
        let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
        assert_eq!(hex, ECHARTS_SHA256);
        assert!(!ECHARTS_JS.to_ascii_lowercase().contains("</script"));
    }

    #[test]
    fn data_cannot_close_the_script_element() {
        let json = serde_json::to_string(&"</script><script>alert(1)</script>").unwrap();
        let safe = json_for_script(&json);
        assert!(!safe.contains('<'));
        let back: String = serde_json::from_str(&safe).unwrap();
        assert_eq!(back, "</script><script>alert(1)</script>");
    }
}
