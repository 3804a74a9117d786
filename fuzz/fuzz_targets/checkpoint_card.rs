//! A checkpoint's card (JSON): never a panic; a card that parses describes a model
//! within the size bound, and building a small one gives the count the card states.
#![no_main]

use burn::module::Module;
use burn::tensor::Device;
use dtzoo::model::DecisionTransformer;
use dtzoo::zoo::Card;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(card) = Card::parse(text, Path::new("fuzz/card.json")) {
        let model = &card.variant.model;
        assert!(model.check().is_ok());
        assert_eq!(model.params(), card.params as u128);
        // Built only where that stays within the fuzzer's memory limit.
        if card.params <= 1 << 20 {
            let built = DecisionTransformer::new(model, &Device::flex());
            assert_eq!(built.num_params(), card.params);
        }
    }
});
