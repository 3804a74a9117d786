//! An expert's options as text, `lacam:seed=3,swap=false`: each expert crate says
//! which keys it takes and what they mean, so the registry that builds experts knows
//! none of them.

use std::str::FromStr;
use thiserror::Error;

#[derive(Debug, Clone, PartialEq, Error)]
pub enum OptionError {
    #[error("unknown option {0:?}")]
    Unknown(String),
    #[error("{0:?} is not key=value")]
    NotKeyValue(String),
    #[error("{key}={value} {why}")]
    Bad {
        key: String,
        value: String,
        why: String,
    },
}

/// Options an expert takes as `key=value` pairs.
pub trait Configure {
    /// The keys and what they take, for `dtzoo expert list`: `seed=N, swap=BOOL`.
    fn keys(&self) -> &'static str;
    /// Sets `key` to `value`.
    fn set(&mut self, key: &str, value: &str) -> Result<(), OptionError>;
}

/// `value` as the type `key` takes.
pub fn parse<T: FromStr>(key: &str, value: &str) -> Result<T, OptionError> {
    value.parse().map_err(|_| OptionError::Bad {
        key: key.to_string(),
        value: value.to_string(),
        why: "is not a valid value".into(),
    })
}

/// `config` with every `key=value` of `text` (comma-separated) set.
pub fn configure<C: Configure>(mut config: C, text: &str) -> Result<C, OptionError> {
    for item in text.split(',').filter(|s| !s.is_empty()) {
        let (k, v) = item
            .split_once('=')
            .ok_or_else(|| OptionError::NotKeyValue(item.to_string()))?;
        config.set(k.trim(), v.trim())?;
    }
    Ok(config)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Default, PartialEq)]
    struct Two {
        n: u32,
        on: bool,
    }

    impl Configure for Two {
        fn keys(&self) -> &'static str {
            "n=N, on=BOOL"
        }
        fn set(&mut self, key: &str, value: &str) -> Result<(), OptionError> {
            match key {
                "n" => self.n = parse(key, value)?,
                "on" => self.on = parse(key, value)?,
                _ => return Err(OptionError::Unknown(key.into())),
            }
            Ok(())
        }
    }

    #[test]
    fn options_set_their_fields_and_refuse_the_rest() {
        assert_eq!(
            configure(Two::default(), "n=3, on=true").unwrap(),
            Two { n: 3, on: true }
        );
        assert_eq!(configure(Two::default(), "").unwrap(), Two::default());
        assert!(matches!(
            configure(Two::default(), "m=1"),
            Err(OptionError::Unknown(_))
        ));
        assert!(configure(Two::default(), "n=x").is_err());
        assert!(configure(Two::default(), "n").is_err());
    }
}
