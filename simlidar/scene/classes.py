"""Semantic classes shared by scenes and point labels (ids stored in every labelled point)."""

SEMANTIC_CLASSES: dict[str, int] = {
    "unlabelled": 0,
    "person": 1,
    "ground": 2,
    "building": 3,
    "wall": 4,
    "vegetation": 5,
    "vehicle": 6,
    "pole": 7,
    "prop": 8,
}
PERSON_CLASS = SEMANTIC_CLASSES["person"]
CLASS_NAMES = {v: k for k, v in SEMANTIC_CLASSES.items()}
