//! How the agents act: every acting lever's options, one file each, gathered into one
//! typed value, [`Acting`], that the flags fill (clap), the zoo's presets name (TOML),
//! and the run store keeps and `--resume` reads back (JSON), with no hand mapping
//! between them. A new lever is a file with its options (an `Args` + serde struct that
//! implements [`LeverOptions`]) and its rule (a [`Lever`]), and one line in the
//! `levers!` list below (its module and its options' type): the list declares the
//! module and gives the flags, the stored field and the order in which the rollout
//! calls the rules.

mod legacy;
pub mod lever;
mod overrides;
pub mod pick;
mod preset;
mod setting;
pub mod value;

pub use back_off::BackOffOptions;
pub use detour::{DEFAULT_PENALTY as DEFAULT_DETOUR_PENALTY, Detour, DetourOptions, Resting};
pub use history::{Clock, HistoryOptions, Window};
pub use lever::Lever;
pub use masks::MaskOptions;
pub use moves::{MovesOptions, Proposer};
pub use overrides::Overrides;
pub use preset::{Figures, PAPER, Preset, RunOptions, StoredOptionsError};
pub use sample::SampleOptions;
pub use setting::Setting;
pub use shield::{Ranked, Shield, ShieldOptions};
pub use takeover::{Llm, TakeoverOptions};
pub use target::{Target, TargetOptions, shortest_path_return, shortest_path_target};
pub use unstick::UnstickOptions;
pub use value::{After, Price};
pub use yielding::YieldOptions;

/// What every lever's options answer.
pub trait LeverOptions: Clone + Default {
    /// Why these values cannot act together, if they cannot.
    fn check(&self) -> Result<(), String> {
        Ok(())
    }
    /// Whether the lever draws from `--seed`.
    fn draws(&self) -> bool {
        false
    }
    /// Whether the lever samples moves at `--unstick-temperature`.
    fn steps_aside(&self) -> bool {
        false
    }
    /// What the lever lets the agents share when it is on.
    fn setting(&self) -> Setting {
        Setting::Decentralised
    }
    /// The same options with the values that change nothing (a switched-off lever's
    /// settings) at their defaults, so that runs that play alike compare equal.
    fn canonical(&self) -> Self {
        self.clone()
    }
    /// The lever's rule over one episode, if it is on.
    fn lever(&self, _acting: &Acting, _instance: &dtzoo_mapf::Instance) -> Option<Box<dyn Lever>> {
        None
    }
}

/// The acting options: one field per lever, in the order the rollout applies them.
macro_rules! levers {
    ($($field:ident: $options:ident,)*) => {
        // Each lever is the module of its name (`src/acting/NAME.rs` or `NAME/mod.rs`).
        $( pub mod $field; )*

        /// How the agents act: each lever's options, and the seed they draw from.
        /// Missing values (in a preset, a stored run) are the paper's.
        #[derive(Debug, Clone, PartialEq, Default, clap::Args, serde::Serialize, serde::Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct Acting {
            $(
                #[command(flatten)]
                pub $field: $field::$options,
            )*
            /// Seed of every lever that draws (episode i uses seed + i) [paper: 0].
            #[arg(long, required = false)]
            pub seed: u64,
        }

        impl Acting {
            /// Why these options cannot act together, if they cannot.
            pub fn check(&self) -> Result<(), String> {
                $( self.$field.check()?; )*
                Ok(())
            }

            /// Whether any lever draws from the seed.
            pub fn draws(&self) -> bool {
                false $( || self.$field.draws() )*
            }

            /// Whether any lever samples moves at `--unstick-temperature`.
            pub fn steps_aside(&self) -> bool {
                false $( || self.$field.steps_aside() )*
            }

            /// What the agents share when they act so: the most of any lever's.
            pub fn setting(&self) -> Setting {
                let mut most = Setting::Decentralised;
                $( most = most.max(self.$field.setting()); )*
                most
            }

            /// The rules of the levers that are on, in the list's order, for one episode.
            pub fn levers(&self, instance: &dtzoo_mapf::Instance) -> Vec<Box<dyn Lever>> {
                let mut levers = Vec::new();
                $( levers.extend(self.$field.lever(self, instance)); )*
                levers
            }

            /// The options with every value that changes no action at its default.
            pub fn canonical(&self) -> Acting {
                let mut a = Acting {
                    $( $field: self.$field.canonical(), )*
                    seed: if self.draws() { self.seed } else { 0 },
                };
                if !a.steps_aside() {
                    a.unstick.unstick_temperature = UnstickOptions::default().unstick_temperature;
                }
                a
            }
        }
    };
}

levers! {
    moves: MovesOptions,
    target: TargetOptions,
    history: HistoryOptions,
    masks: MaskOptions,
    sample: SampleOptions,
    unstick: UnstickOptions,
    yielding: YieldOptions,
    back_off: BackOffOptions,
    detour: DetourOptions,
    shield: ShieldOptions,
    takeover: TakeoverOptions,
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{Args, Command, Parser};

    #[derive(Debug, Parser)]
    struct Flags {
        #[command(flatten)]
        flags: Overrides<Acting>,
    }

    fn over(base: &Acting, argv: &[&str]) -> Acting {
        let cli = Flags::try_parse_from(std::iter::once("t").chain(argv.iter().copied()))
            .unwrap_or_else(|e| panic!("{argv:?}: {e}"));
        cli.flags.over(base).unwrap()
    }

    /// Every option of the shipped levers set away from the paper's, as flags.
    const EVERYTHING: &[&str] = &[
        "--moves",
        "shortest-path",
        "--target",
        "replan",
        "--target-offset",
        "2.5",
        "--window",
        "half",
        "--clock",
        "cap:64",
        "--mask-walls",
        "--sample",
        "--temperature",
        "0.5",
        "--unstick-after",
        "4",
        "--unstick-temperature",
        "2",
        "--yield-after",
        "3",
        "--back-off-after",
        "5",
        "--detour-after",
        "8",
        "--detour-penalty",
        "6",
        "--detour-narrow",
        "2",
        "--detour-memory",
        "3",
        "--shield",
        "pibt+swap",
        "--shield-ranking",
        "blend:1",
        "--llm",
        "openai",
        "--llm-model",
        "m",
        "--llm-base-url",
        "http://127.0.0.1:1/v1",
        "--llm-after",
        "7",
        "--llm-steps",
        "3",
        "--llm-concurrency",
        "2",
        "--llm-timeout",
        "9",
        "--llm-retries",
        "1",
        "--llm-backoff",
        "0",
        "--llm-max-prompt-tokens",
        "99",
        "--llm-price",
        "1,2",
        "--prompts",
        "p",
        "--seed",
        "11",
    ];

    /// [`EVERYTHING`] as options.
    fn everything() -> Acting {
        over(&Acting::default(), EVERYTHING)
    }

    #[test]
    fn no_flag_changes_nothing() {
        let base = everything();
        assert_eq!(over(&base, &[]), base);
        assert_eq!(over(&Acting::default(), &[]), Acting::default());
    }

    /// The list of levers is the only place a lever's options are named: whatever the
    /// list holds, every flag is a field of the stored options, and the options come
    /// back from JSON (the run store) and TOML (a preset) as they went in.
    #[test]
    fn every_flag_is_a_stored_field() {
        fn walk(v: &serde_json::Value, out: &mut Vec<String>) {
            for (k, v) in v.as_object().into_iter().flatten() {
                if v.is_object() {
                    walk(v, out);
                } else {
                    out.push(k.clone());
                }
            }
        }
        let mut leaves = Vec::new();
        walk(
            &serde_json::to_value(Acting::default()).unwrap(),
            &mut leaves,
        );
        let flags = Acting::augment_args(Command::new("t"));
        let mut ids: Vec<String> = flags
            .get_arguments()
            .map(|a| a.get_id().to_string())
            .collect();
        leaves.sort();
        ids.sort();
        assert_eq!(leaves, ids, "the stored options are the flags");
        for acting in [Acting::default(), everything()] {
            let json = serde_json::to_value(&acting).unwrap();
            assert_eq!(serde_json::from_value::<Acting>(json).unwrap(), acting);
            let text = toml::to_string(&acting).unwrap();
            assert_eq!(toml::from_str::<Acting>(&text).unwrap(), acting);
        }
    }

    /// Each flag given reaches its own field: every one of them set away from the
    /// paper's shows as an override of the paper's preset.
    #[test]
    fn every_flag_given_reaches_its_field() {
        let all = everything();
        assert_eq!(all.check(), Ok(()));
        let overrides = preset::RunOptions::new(PAPER, &Acting::default(), &all, 0).overrides;
        let given = EVERYTHING.iter().filter(|a| a.starts_with("--")).count();
        assert_eq!(overrides.len(), given, "{overrides:?}");
    }

    #[test]
    fn flags_override_a_preset_and_turn_its_levers_off() {
        let base = everything();
        let a = over(
            &base,
            &[
                "--mask-walls",
                "false",
                "--yield-after",
                "off",
                "--seed",
                "2",
            ],
        );
        assert!(!a.masks.mask_walls && !a.yielding.yield_after.is_on());
        assert_eq!(a.seed, 2);
        assert_eq!(
            a.unstick, base.unstick,
            "what is not given stays the preset's"
        );
        let b = over(&Acting::default(), &["--mask-walls"]);
        assert!(b.masks.mask_walls);
    }

    #[test]
    fn unknown_or_malformed_stored_options_are_errors() {
        let mut v = serde_json::to_value(everything()).unwrap();
        v["yielding"]["yield_after"] = serde_json::json!(0);
        assert!(serde_json::from_value::<Acting>(v.clone()).is_err());
        v["yielding"]["yield_after"] = serde_json::json!(2);
        v["yielding"]["yield_soon"] = serde_json::json!(true);
        assert!(serde_json::from_value::<Acting>(v.clone()).is_err());
        let mut w = serde_json::to_value(Acting::default()).unwrap();
        w["teleport"] = serde_json::json!({});
        assert!(serde_json::from_value::<Acting>(w).is_err());
        let bad_shield = serde_json::json!({"shield": {"shield": "cbs"}});
        assert!(serde_json::from_value::<Acting>(bad_shield).is_err());
        // A stored run's options: typed, or flat from before presets; else an error.
        let run = preset::RunOptions::new("card", &Acting::default(), &everything(), 3);
        assert_eq!(RunOptions::from_json(&run.to_json()).unwrap(), run);
        assert!(RunOptions::from_json(&serde_json::json!({"acting": {"x": 1}})).is_err());
        assert!(RunOptions::from_json(&serde_json::json!({"target": "far"})).is_err());
    }

    #[test]
    fn options_that_change_nothing_compare_equal() {
        let mut a = Acting {
            seed: 5,
            ..Acting::default()
        };
        a.sample.temperature = 3.0;
        a.detour.detour_penalty = 2;
        a.takeover.llm_model = "x".into();
        assert_eq!(a.canonical(), Acting::default());
        let mut drawn = Acting {
            seed: 5,
            ..Acting::default()
        };
        drawn.sample.sample = true;
        assert_eq!(drawn.canonical().seed, 5);
    }

    #[test]
    fn inconsistent_options_are_refused() {
        let fixed = over(
            &Acting::default(),
            &["--target", "3", "--target-offset", "1"],
        );
        assert!(fixed.check().is_err());
        let ranked = over(&Acting::default(), &["--shield-ranking", "distance"]);
        assert!(ranked.check().is_err());
        let narrow = over(&Acting::default(), &["--detour-narrow", "2"]);
        assert!(narrow.check().is_err());
        let resting = over(&Acting::default(), &["--on-goal-target", "crowded:19.7"]);
        assert!(resting.check().is_err());
        let replanned = over(&resting, &["--target", "replan"]);
        assert!(replanned.check().is_ok());
    }
}
