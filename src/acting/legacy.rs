//! Runs stored before presets kept their options flat (`{"target": "replan",
//! "mask_walls": true, ...}`); this reads them into the typed options, so old runs
//! still report, compare and resume. Nothing writes that form any more.

use super::{Acting, After, Price};
use serde_json::Value;

/// The options and the instance limit of a flat stored run.
pub(super) fn read(o: &Value) -> Result<(Acting, usize), String> {
    let map = o.as_object().ok_or("not a JSON object")?;
    let mut a = Acting::default();
    for (key, v) in map {
        let text = || v.as_str().ok_or(format!("`{key}`: not a string"));
        let float = || v.as_f64().ok_or(format!("`{key}`: not a number"));
        let after = || match v {
            Value::Null => Ok(After::OFF),
            v => v
                .as_u64()
                .and_then(|n| u32::try_from(n).ok())
                .filter(|n| *n > 0)
                .map(After::steps)
                .ok_or(format!("`{key}`: not a step count")),
        };
        let parse = |t: &str| format!("`{key}`: {t}");
        match key.as_str() {
            "target" => a.target.target = text()?.parse().map_err(|e: String| parse(&e))?,
            "target_offset" => a.target.target_offset = float()? as f32,
            "window" => a.history.window = text()?.parse().map_err(|e: String| parse(&e))?,
            "clock" => a.history.clock = text()?.parse().map_err(|e: String| parse(&e))?,
            "mask_walls" => a.masks.mask_walls = v.as_bool().unwrap_or(false),
            "sample" => a.sample.sample = v.as_bool().unwrap_or(false),
            "temperature" if !v.is_null() => a.sample.temperature = float()? as f32,
            "seed" if !v.is_null() => a.seed = v.as_u64().ok_or(parse("not a seed"))?,
            "unstick_after" => a.unstick.unstick_after = after()?,
            "unstick_temperature" if !v.is_null() => {
                a.unstick.unstick_temperature = float()? as f32;
            }
            "yield_after" => a.yielding.yield_after = after()?,
            "back_off_after" => a.back_off.back_off_after = after()?,
            "detour_after" => a.detour.detour_after = after()?,
            "detour_penalty" => {
                a.detour.detour_penalty = v
                    .as_u64()
                    .and_then(|n| u32::try_from(n).ok())
                    .ok_or(parse("not a penalty"))?;
            }
            "detour_narrow" => a.detour.detour_narrow = after()?,
            "detour_memory" => a.detour.detour_memory = after()?,
            "shield" => a.shield.shield = text()?.parse().map_err(|e: String| parse(&e))?,
            "shield_ranking" => {
                a.shield.shield_ranking = text()?.parse().map_err(|e: String| parse(&e))?;
            }
            "llm" => a.takeover.llm = text()?.parse().map_err(|e: String| parse(&e))?,
            "llm_model" if !v.is_null() => a.takeover.llm_model = text()?.to_string(),
            "llm_after" if !v.is_null() => {
                a.takeover.llm_after = v.as_u64().and_then(|n| u32::try_from(n).ok());
            }
            "llm_steps" if !v.is_null() => {
                a.takeover.llm_steps = v
                    .as_u64()
                    .and_then(|n| u32::try_from(n).ok())
                    .ok_or(parse("not a step count"))?;
            }
            "llm_price" if !v.is_null() => {
                let p: Vec<f64> =
                    serde_json::from_value(v.clone()).map_err(|e| parse(&e.to_string()))?;
                if let [prompt, completion] = p[..] {
                    a.takeover.llm_price = Price { prompt, completion };
                }
            }
            "limit"
            | "temperature"
            | "seed"
            | "unstick_temperature"
            | "llm_model"
            | "llm_after"
            | "llm_steps"
            | "llm_price" => {}
            _ => return Err(format!("unknown option `{key}`")),
        }
    }
    let limit = o["limit"].as_u64().unwrap_or(0) as usize;
    a.check()?;
    Ok((a, limit))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::acting::{Clock, Ranked, Shield, Target};
    use serde_json::json;

    #[test]
    fn a_flat_card_run_reads_as_its_typed_options() {
        let stored = json!({
            "target": "replan", "window": "chunked", "mask_walls": true, "sample": false,
            "temperature": null, "seed": 0, "limit": 0, "unstick_after": 4,
            "unstick_temperature": 2.0, "llm": "none", "llm_model": null, "llm_price": null,
            "llm_after": null, "llm_steps": null, "clock": "cap:64", "target_offset": 5.0,
            "yield_after": 4, "detour_after": 8, "detour_penalty": 8, "detour_narrow": 2,
            "detour_memory": 3
        });
        let (a, limit) = read(&stored).unwrap();
        assert_eq!(limit, 0);
        assert_eq!(a.target.target, Target::Replan);
        assert_eq!(a.history.clock, Clock::Capped(64));
        assert!(a.masks.mask_walls);
        assert_eq!(a.unstick.unstick_after, After::steps(4));
        assert_eq!(a.detour.detour_memory, After::steps(3));
        assert_eq!(a.shield.shield, Shield::None);
        let shielded =
            json!({"target": "replan", "shield": "pibt+swap", "shield_ranking": "blend:1"});
        let (s, _) = read(&shielded).unwrap();
        assert_eq!(s.shield.shield_ranking, Ranked::Blend(1.0));
    }

    #[test]
    fn unknown_or_malformed_flat_options_are_refused() {
        assert!(read(&json!({"target": "far"})).is_err());
        assert!(read(&json!({"yield_after": 0})).is_err());
        assert!(read(&json!({"teleport": true})).is_err());
        assert!(read(&json!({"shield_ranking": "distance"})).is_err());
    }
}
