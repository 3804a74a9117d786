//! When to try a request again: the server's Retry-After (seconds, or an HTTP date),
//! else an exponential back-off with jitter, so that many clients that failed together
//! do not come back together.

use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// The longest wait dtzoo accepts from a server.
const MOST: Duration = Duration::from_secs(120);

/// The wait a Retry-After value asks for at `now`: delay-seconds or an IMF-fixdate
/// (`Sun, 06 Nov 1994 08:49:37 GMT`, the form RFC 9110 has senders use); a date in
/// the past is no wait. `None` where the value is neither.
pub fn retry_after(value: &str, now: SystemTime) -> Option<Duration> {
    let value = value.trim();
    if let Ok(s) = value.parse::<f64>() {
        return (s.is_finite() && s >= 0.0).then(|| Duration::from_secs_f64(s).min(MOST));
    }
    let at = UNIX_EPOCH + Duration::from_secs(http_date(value)?);
    Some(at.duration_since(now).unwrap_or(Duration::ZERO).min(MOST))
}

/// Seconds since the epoch of an IMF-fixdate.
fn http_date(text: &str) -> Option<u64> {
    let rest = text.split_once(", ")?.1;
    let parts: Vec<&str> = rest.split(' ').collect();
    let [day, month, year, time, "GMT"] = parts[..] else {
        return None;
    };
    let month = [
        "Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec",
    ]
    .iter()
    .position(|m| *m == month)? as i64
        + 1;
    let (day, year): (i64, i64) = (day.parse().ok()?, year.parse().ok()?);
    let hms: Vec<i64> = time
        .split(':')
        .map(|x| x.parse().ok())
        .collect::<Option<_>>()?;
    let [h, m, s] = hms[..] else { return None };
    if !(1..=31).contains(&day)
        || !(0..24).contains(&h)
        || !(0..60).contains(&m)
        || !(0..61).contains(&s)
    {
        return None;
    }
    let secs = days_from_civil(year, month, day) * 86_400 + h * 3600 + m * 60 + s;
    u64::try_from(secs).ok()
}

/// Days from 1970-01-01 to a date of the proleptic Gregorian calendar.
fn days_from_civil(y: i64, m: i64, d: i64) -> i64 {
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let doy = (153 * (if m > 2 { m - 3 } else { m + 9 }) + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// The back-off before retry `attempt` (1 for the first): `first` doubled at each
/// retry, capped at 30 s, of which a random share (`unit` in [0, 1)) is taken off down
/// to half ("equal jitter").
pub fn backoff(first: Duration, attempt: u32, unit: f64) -> Duration {
    let full = first
        .saturating_mul(1 << attempt.saturating_sub(1).min(16))
        .min(Duration::from_secs(30));
    full.mul_f64(0.5 + 0.5 * unit.clamp(0.0, 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retry_after_reads_seconds_and_dates() {
        let now = UNIX_EPOCH + Duration::from_secs(784_111_777); // Sun, 06 Nov 1994 08:49:37 GMT
        assert_eq!(retry_after("3", now), Some(Duration::from_secs(3)));
        assert_eq!(retry_after(" 0.5 ", now), Some(Duration::from_millis(500)));
        assert_eq!(retry_after("100000", now), Some(MOST));
        assert_eq!(
            retry_after("Sun, 06 Nov 1994 08:49:47 GMT", now),
            Some(Duration::from_secs(10))
        );
        assert_eq!(
            retry_after("Sun, 06 Nov 1994 08:49:00 GMT", now),
            Some(Duration::ZERO)
        );
        assert_eq!(
            retry_after(
                "Thu, 01 Jan 2026 00:00:00 GMT",
                UNIX_EPOCH + Duration::from_secs(1_767_225_590)
            ),
            Some(Duration::from_secs(10)),
            "2026-01-01 is 1,767,225,600 s after the epoch"
        );
        for junk in [
            "-1",
            "soon",
            "Sun, 06 Nov 1994 08:49:47 PST",
            "Sun, 32 Nov 1994 08:49:47 GMT",
            "",
        ] {
            assert_eq!(retry_after(junk, now), None, "{junk:?}");
        }
    }

    #[test]
    fn backoff_doubles_is_capped_and_jitters_down_to_half() {
        let first = Duration::from_millis(500);
        assert_eq!(backoff(first, 1, 0.999_999).as_millis(), 499);
        assert_eq!(backoff(first, 3, 0.0), Duration::from_secs(1));
        assert_eq!(backoff(first, 3, 1.0), Duration::from_secs(2));
        assert_eq!(backoff(first, 40, 1.0), Duration::from_secs(30));
        let spread: std::collections::BTreeSet<u128> = (0..10)
            .map(|i| backoff(first, 2, i as f64 / 10.0).as_millis())
            .collect();
        assert_eq!(spread.len(), 10, "different draws, different waits");
    }
}
