"""The tire on a flat rigid ground: the inflate-and-load rig (``rig``) and its penalty contact
between the tire's outer segments and the ground plane (``ground_contact``)."""
