/* The sentences fm-sync-bench has espeak-ng speak and PocketSphinx listen to. Together they hold
 * every phoneme of the library's set (fm-sync-bench checks that for each voice, since espeak-ng
 * pronounces a word differently in each), many bilabials (P B M: the lips must shut there), and
 * only words of the CMU dictionary PocketSphinx ships, so that the transcript aligns without
 * espeak-ng's help. The rarer phonemes each come more than once: ZH (measure, beige, vision,
 * treasure, usual), OY (boy, noisy, toy, coin), UH (book, could, push, wooden, good), AW (brown,
 * mouse, hour, around, house). */
#ifndef SYNC_SENTENCES_H
#define SYNC_SENTENCES_H

static const char *const SYNC_SENTENCES[] = {
    "The boy put the big brown map in my bag.",
    "Please bring me the blue umbrella before the storm.",
    "My mother made apple pie for the whole family.",
    "She measured the beige fabric with a tape measure.",
    "The young bird sang a happy song in the morning.",
    "Bob keeps a pet mouse in a box by the pump.",
    "Judge Thompson thought the jam was too sweet.",
    "We could push the wooden cart up the hill.",
    "A noisy toy made the baby cry for an hour.",
    "The cheap chair broke when Paul sat on it.",
    "His vision of the treasure was not usual.",
    "Many people sleep better with the window open.",
    "Maybe the bus will stop by the bank at noon.",
    "The thin moth flew around the warm lamp.",
    "Every morning the farmer feeds the sheep and the pigs.",
    "Mike bought a bright purple bike in May.",
    "The cowboy rode his horse along the muddy path.",
    "Put the good book back on the top shelf.",
    "Both brothers play the trumpet in the band.",
    "The captain found a map of the bay in a coin purse.",
    "A warm bath might help the pain in your arm.",
    "Jump over the puddle and grab the blue ball.",
    "The zoo keeper gave the zebra a pumpkin.",
    "Thank you for the lovely house by the beach.",
};

#define SYNC_SENTENCE_COUNT (sizeof SYNC_SENTENCES / sizeof SYNC_SENTENCES[0])

#endif
