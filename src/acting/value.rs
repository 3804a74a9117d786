//! The small value types of acting options: each parses from its flag's text, prints
//! back to it, and is stored as that text (or as a number), so a flag, a preset and a
//! stored run spell a value alike.

use std::fmt;
use std::str::FromStr;

/// Serde as the type's `Display` / `FromStr` text.
macro_rules! text_serde {
    ($($t:ty),* $(,)?) => {$(
        impl serde::Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.collect_str(self)
            }
        }
        impl<'de> serde::Deserialize<'de> for $t {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let text = String::deserialize(d)?;
                text.parse().map_err(serde::de::Error::custom)
            }
        }
    )*};
}
pub(crate) use text_serde;

/// A rule that acts after N steps of something (N ≥ 1), or not at all: `--yield-after 2`,
/// `--yield-after off`. Stored as N or null.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "Option<u32>", into = "Option<u32>")]
pub struct After(Option<u32>);

impl After {
    pub const OFF: After = After(None);

    /// After `n` steps; `n` = 0 is off.
    pub fn steps(n: u32) -> After {
        After((n > 0).then_some(n))
    }

    pub fn get(self) -> Option<u32> {
        self.0
    }

    pub fn is_on(self) -> bool {
        self.0.is_some()
    }
}

impl TryFrom<Option<u32>> for After {
    type Error = String;
    fn try_from(v: Option<u32>) -> Result<Self, Self::Error> {
        match v {
            Some(0) => Err("a step count of 0 (write null for off)".into()),
            v => Ok(After(v)),
        }
    }
}

impl From<After> for Option<u32> {
    fn from(a: After) -> Option<u32> {
        a.0
    }
}

impl FromStr for After {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "off" => Ok(After::OFF),
            _ => match s.parse::<u32>() {
                Ok(n) if n > 0 => Ok(After(Some(n))),
                _ => Err(format!("`{s}`: a number of steps (1 or more) or `off`")),
            },
        }
    }
}

impl fmt::Display for After {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(n) => write!(f, "{n}"),
            None => f.write_str("off"),
        }
    }
}

/// US dollars per million prompt and completion tokens: `--llm-price 2.5,10`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Price {
    pub prompt: f64,
    pub completion: f64,
}

impl Price {
    /// GPT-4o's.
    pub const GPT_4O: Price = Price {
        prompt: 2.5,
        completion: 10.0,
    };

    /// What `prompt` and `completion` tokens cost.
    pub fn cost(self, prompt: u64, completion: u64) -> f64 {
        (prompt as f64 * self.prompt + completion as f64 * self.completion) / 1e6
    }
}

impl FromStr for Price {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || format!("`{s}`: IN,OUT, dollars per million prompt and completion tokens");
        let (a, b) = s.split_once(',').ok_or_else(bad)?;
        let parse = |v: &str| {
            v.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v >= 0.0)
        };
        match (parse(a), parse(b)) {
            (Some(prompt), Some(completion)) => Ok(Price { prompt, completion }),
            _ => Err(bad()),
        }
    }
}

impl fmt::Display for Price {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{},{}", self.prompt, self.completion)
    }
}

text_serde!(Price);

/// A finite number: an option's value that must be one (`--target-offset`, temperatures).
pub fn finite(s: &str) -> Result<f32, String> {
    s.parse::<f32>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| format!("`{s}`: a number"))
}

/// A number above 0 (a temperature).
pub fn positive(s: &str) -> Result<f32, String> {
    match finite(s) {
        Ok(v) if v > 0.0 => Ok(v),
        _ => Err(format!("`{s}`: a number above 0")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_parse_print_and_store_alike() {
        for text in ["off", "1", "12"] {
            let a: After = text.parse().unwrap();
            assert_eq!(a.to_string(), text);
            let json = serde_json::to_string(&a).unwrap();
            assert_eq!(serde_json::from_str::<After>(&json).unwrap(), a);
        }
        assert_eq!(serde_json::to_string(&After::OFF).unwrap(), "null");
        assert!("0".parse::<After>().is_err() && "-1".parse::<After>().is_err());
        assert!(serde_json::from_str::<After>("0").is_err());
    }

    #[test]
    fn prices_parse_print_and_store_alike() {
        let p: Price = "2.5,10".parse().unwrap();
        assert_eq!(p, Price::GPT_4O);
        assert_eq!(serde_json::to_string(&p).unwrap(), "\"2.5,10\"");
        assert!((p.cost(1_000_000, 100_000) - 3.5).abs() < 1e-9);
        for bad in ["2.5", "a,b", "-1,2", "inf,1"] {
            assert!(bad.parse::<Price>().is_err(), "{bad}");
        }
    }

    #[test]
    fn temperatures_are_above_zero() {
        assert_eq!(positive("0.5"), Ok(0.5));
        assert!(positive("0").is_err() && positive("nan").is_err() && positive("x").is_err());
        assert!(finite("inf").is_err());
    }
}
