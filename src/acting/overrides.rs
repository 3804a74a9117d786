//! Flags that override a preset: the acting flags parsed as they were given, applied
//! over a base value with clap's own update, so a flag left out keeps the preset's value.

use clap::{ArgMatches, Args, Command, FromArgMatches};
use std::marker::PhantomData;

/// The flags of `T` as given on the command line (none of them required, none with a
/// default: what is not given is not there).
#[derive(Debug, Clone)]
pub struct Overrides<T> {
    matches: ArgMatches,
    of: PhantomData<T>,
}

impl<T: Args> Args for Overrides<T> {
    fn augment_args(cmd: Command) -> Command {
        T::augment_args(cmd)
    }
    fn augment_args_for_update(cmd: Command) -> Command {
        T::augment_args_for_update(cmd)
    }
}

impl<T> FromArgMatches for Overrides<T> {
    fn from_arg_matches(matches: &ArgMatches) -> Result<Self, clap::Error> {
        Ok(Overrides {
            matches: matches.clone(),
            of: PhantomData,
        })
    }
    fn update_from_arg_matches(&mut self, matches: &ArgMatches) -> Result<(), clap::Error> {
        self.matches = matches.clone();
        Ok(())
    }
}

impl<T: Args + FromArgMatches + Clone> Overrides<T> {
    /// The flags `args` (`["--sample", "true"]`, no program name), parsed as the
    /// command line parses them: for callers that are not the command line.
    pub fn parse<S: AsRef<str>>(args: &[S]) -> Result<Overrides<T>, clap::Error> {
        let cmd = T::augment_args(Command::new("flags").no_binary_name(true));
        let matches = cmd.try_get_matches_from(args.iter().map(AsRef::as_ref))?;
        Ok(Overrides {
            matches,
            of: PhantomData,
        })
    }

    /// `base` with every given flag's value in place of its own.
    pub fn over(&self, base: &T) -> Result<T, clap::Error> {
        let mut value = base.clone();
        value.update_from_arg_matches(&self.matches)?;
        Ok(value)
    }

    /// The flags given on the command line (not from the environment), as `--name`.
    pub fn given(&self) -> Vec<String> {
        let cmd = T::augment_args(Command::new("flags"));
        cmd.get_arguments()
            .filter(|a| {
                self.matches
                    .try_contains_id(a.get_id().as_str())
                    .unwrap_or(false)
                    && self.matches.value_source(a.get_id().as_str())
                        == Some(clap::parser::ValueSource::CommandLine)
            })
            .map(|a| format!("--{}", a.get_long().unwrap_or(a.get_id().as_str())))
            .collect()
    }
}
