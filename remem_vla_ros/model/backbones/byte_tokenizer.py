# Copyright 2026 The remem_vla_ros Authors
# SPDX-License-Identifier: Apache-2.0
"""An in-code byte-level tokenizer with Qwen's special tokens, for offline random Qwen3-VLs.

The 256 ByteLevel symbols and no merges: every UTF-8 byte is one token, exactly the
pre-tokenisation Qwen2's tokenizer does before its merges, so the prompt layout (specials, image
pads, left padding) is the real one without downloading a vocabulary.
"""
from __future__ import annotations

from tokenizers import Tokenizer, decoders, models, pre_tokenizers
from transformers import PreTrainedTokenizerFast

# Qwen2/Qwen3 special tokens the prompt uses; <|endoftext|> doubles as the padding token.
SPECIAL_TOKENS = ('<|endoftext|>', '<|im_start|>', '<|im_end|>', '<|vision_start|>',
                  '<|vision_end|>', '<|image_pad|>', '<|video_pad|>')


def byte_level_tokenizer() -> PreTrainedTokenizerFast:
    """A transformers fast tokenizer: ids 0-255 are bytes, then the special tokens."""
    alphabet = sorted(pre_tokenizers.ByteLevel.alphabet())
    backend = Tokenizer(models.BPE(vocab={s: i for i, s in enumerate(alphabet)}, merges=[]))
    backend.pre_tokenizer = pre_tokenizers.ByteLevel(add_prefix_space=False, use_regex=True)
    backend.decoder = decoders.ByteLevel()
    backend.add_special_tokens(list(SPECIAL_TOKENS))
    return PreTrainedTokenizerFast(tokenizer_object=backend, pad_token='<|endoftext|>',
                                   eos_token='<|im_end|>', padding_side='left')
