"""Check values of the warped-hypertime experiments on the shared data, computed by an
independent float64 implementation; shared by the tests."""

# MSE per test file (weeks 0..6) of the door experiment, clipping as the reference, no rounding.
DOOR_MSE = {
    ("Mean", None): [0.10418, 0.08994, 0.07722, 0.08350, 0.08487, 0.06812, 0.07487],
    ("Hist", 4): [0.08889, 0.07938, 0.07191, 0.07647, 0.07682, 0.06573, 0.06963],
    ("Hist", 12): [0.08296, 0.07635, 0.07057, 0.07426, 0.07029, 0.06372, 0.06637],
    ("Hist", 24): [0.08088, 0.07308, 0.06985, 0.07433, 0.06973, 0.06459, 0.06581],
    ("FreMEn", 1): [0.08800, 0.07922, 0.07051, 0.07582, 0.07640, 0.06482, 0.06929],
    ("FreMEn", 2): [0.08293, 0.07275, 0.06828, 0.07508, 0.06973, 0.06463, 0.06659],
    ("FreMEn", 3): [0.07889, 0.06853, 0.06616, 0.07380, 0.06496, 0.06394, 0.06484],
    ("FreMEn", 4): [0.07520, 0.07001, 0.06880, 0.07114, 0.06413, 0.06110, 0.06356],
    ("FreMEn", 5): [0.07338, 0.06825, 0.06963, 0.07329, 0.06363, 0.06249, 0.06393],
}

# Places of activity_witham/location.names, in id order.
WITHAM_PLACES = [
    "Outside",
    "Student_Workplaces",
    "Main_Entrance",
    "Resting_Area",
    "Bathrooms",
    "Kitchenette",
    "Postdocs_Workplaces",
    "Entrance_Hall",
]
