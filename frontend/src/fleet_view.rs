//! The fleet page's view as its address says it — filters, search, sort and page — so that a
//! view can be shared and survives a reload; and the API path of its page of pumps.

/// What the fleet page shows. Empty strings and `None` are "all".
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FleetView {
    pub site: String,
    pub pump_type_id: Option<i64>,
    /// `below`, `warning`, `beyond`, `no_data` or "".
    pub status: String,
    /// Serial search.
    pub q: String,
    /// The API's `sort` (serial, site, type, status, leakage, last_test, projected).
    pub sort: String,
    pub descending: bool,
    /// 1-based.
    pub page: usize,
}

/// The default order: the worst first (status, then flow, descending).
pub const DEFAULT_SORT: &str = "status";
/// Pumps per page of the table.
pub const PER_PAGE: usize = 50;

const STATUSES: [&str; 4] = ["below", "warning", "beyond", "no_data"];
const SORTS: [&str; 7] = [
    "serial",
    "site",
    "type",
    "status",
    "leakage",
    "last_test",
    "projected",
];

impl Default for FleetView {
    fn default() -> Self {
        Self {
            site: String::new(),
            pump_type_id: None,
            status: String::new(),
            q: String::new(),
            sort: DEFAULT_SORT.into(),
            descending: true,
            page: 1,
        }
    }
}

/// Percent-encode `text` for a query value (unreserved characters as they are).
pub fn encode(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for b in text.bytes() {
        match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' | b'~' => {
                out.push(b as char)
            }
            _ => out += &format!("%{b:02X}"),
        }
    }
    out
}

impl FleetView {
    /// The view of an address's query, by `get` (the router's decoded values); what it does not
    /// know is left at the default.
    pub fn from_query(get: impl Fn(&str) -> Option<String>) -> Self {
        let d = Self::default();
        let sort = get("sort").filter(|s| SORTS.contains(&s.as_str()));
        let descending = match get("order").as_deref() {
            Some("asc") => false,
            Some("desc") => true,
            // Only the default sort is descending by default.
            _ => sort.is_none(),
        };
        Self {
            site: get("site").unwrap_or_default(),
            pump_type_id: get("type").and_then(|t| t.parse().ok()),
            status: get("status")
                .filter(|s| STATUSES.contains(&s.as_str()))
                .unwrap_or_default(),
            q: get("q").unwrap_or_default(),
            sort: sort.unwrap_or(d.sort),
            descending,
            page: get("page")
                .and_then(|p| p.parse().ok())
                .filter(|&p| p >= 1)
                .unwrap_or(1),
        }
    }

    fn filters(&self) -> Vec<(&'static str, String)> {
        let mut out = Vec::new();
        if !self.site.is_empty() {
            out.push(("site", encode(&self.site)));
        }
        if let Some(t) = self.pump_type_id {
            out.push(("type", t.to_string()));
        }
        if !self.status.is_empty() {
            out.push(("status", self.status.clone()));
        }
        let q = self.q.trim();
        if !q.is_empty() {
            out.push(("q", encode(q)));
        }
        out
    }

    /// The page's own address: `/` and what differs from the default.
    pub fn href(&self) -> String {
        let mut parts = self.filters();
        if self.sort != DEFAULT_SORT || !self.descending {
            parts.push(("sort", self.sort.clone()));
            parts.push((
                "order",
                (if self.descending { "desc" } else { "asc" }).into(),
            ));
        }
        if self.page > 1 {
            parts.push(("page", self.page.to_string()));
        }
        join("/", &parts)
    }

    /// `GET /api/fleet` for this view's page of [`PER_PAGE`] pumps.
    pub fn api_path(&self) -> String {
        let mut parts = self.filters();
        // The API names the type filter `pump_type_id`.
        for p in &mut parts {
            if p.0 == "type" {
                p.0 = "pump_type_id";
            }
        }
        parts.push(("sort", self.sort.clone()));
        parts.push((
            "order",
            (if self.descending { "desc" } else { "asc" }).into(),
        ));
        parts.push(("per_page", PER_PAGE.to_string()));
        parts.push(("page", self.page.to_string()));
        join("/api/fleet", &parts)
    }

    /// The CSV of every pump this view's filters and sort pass.
    pub fn csv_path(&self) -> String {
        let api = self.api_path();
        let query = api.split_once('?').map_or("", |(_, q)| q);
        let kept: Vec<&str> = query
            .split('&')
            .filter(|p| !p.starts_with("per_page=") && !p.starts_with("page="))
            .collect();
        format!("/api/fleet.csv?{}", kept.join("&"))
    }

    /// The view sorted by `key`: a second click on the same key turns the order round.
    pub fn sorted_by(&self, key: &str) -> Self {
        let descending = if self.sort == key {
            !self.descending
        } else {
            key == DEFAULT_SORT
        };
        Self {
            sort: key.into(),
            descending,
            page: 1,
            ..self.clone()
        }
    }

    /// The number of pages of `total` pumps (at least 1).
    pub fn pages(total: usize) -> usize {
        total.div_ceil(PER_PAGE).max(1)
    }

    /// Whether any filter or search is set.
    pub fn filtered(&self) -> bool {
        !self.filters().is_empty()
    }
}

fn join(path: &str, parts: &[(&str, String)]) -> String {
    if parts.is_empty() {
        return path.into();
    }
    let query: Vec<String> = parts.iter().map(|(k, v)| format!("{k}={v}")).collect();
    format!("{path}?{}", query.join("&"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn from(pairs: &[(&str, &str)]) -> FleetView {
        let map: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        FleetView::from_query(|k| map.get(k).cloned())
    }

    #[test]
    fn the_default_view_is_the_bare_address_and_the_worst_first() {
        let v = from(&[]);
        assert_eq!(v, FleetView::default());
        assert_eq!(v.href(), "/");
        assert_eq!(
            v.api_path(),
            "/api/fleet?sort=status&order=desc&per_page=50&page=1"
        );
    }

    #[test]
    fn a_view_goes_to_its_address_and_back() {
        let v = FleetView {
            site: "Hamburg mill".into(),
            pump_type_id: Some(3),
            status: "warning".into(),
            q: "B01".into(),
            sort: "leakage".into(),
            descending: true,
            page: 4,
        };
        let href = v.href();
        assert_eq!(
            href,
            "/?site=Hamburg%20mill&type=3&status=warning&q=B01&sort=leakage&order=desc&page=4"
        );
        let decoded: Vec<(String, String)> = href[2..]
            .split('&')
            .map(|p| {
                let (k, v) = p.split_once('=').unwrap();
                (k.to_owned(), v.replace("%20", " "))
            })
            .collect();
        let back =
            FleetView::from_query(|k| decoded.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone()));
        assert_eq!(back, v);
        assert_eq!(
            v.api_path(),
            "/api/fleet?site=Hamburg%20mill&pump_type_id=3&status=warning&q=B01&sort=leakage&order=desc&per_page=50&page=4"
        );
        assert_eq!(
            v.csv_path(),
            "/api/fleet.csv?site=Hamburg%20mill&pump_type_id=3&status=warning&q=B01&sort=leakage&order=desc"
        );
    }

    #[test]
    fn unknown_values_fall_back_to_the_default_and_sorting_toggles() {
        let v = from(&[
            ("status", "broken"),
            ("sort", "colour"),
            ("page", "0"),
            ("type", "x"),
        ]);
        assert_eq!(v, FleetView::default());
        let by_serial = v.sorted_by("serial");
        assert_eq!(
            (by_serial.sort.as_str(), by_serial.descending),
            ("serial", false)
        );
        let again = by_serial.sorted_by("serial");
        assert!(again.descending);
        assert!(!from(&[("sort", "serial")]).descending);
        assert_eq!(FleetView::pages(0), 1);
        assert_eq!(FleetView::pages(101), 3);
        assert_eq!(encode("a b&c/é"), "a%20b%26c%2F%C3%A9");
    }
}
